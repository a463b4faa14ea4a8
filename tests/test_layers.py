"""The package's layers only point down, and no import cycle exists.

Every import statement of every module under ``orbsfm/`` is read with ``ast``:
at module level, inside functions and under ``TYPE_CHECKING`` alike, plus
``importlib.import_module`` calls with a literal name. A module may import its
own package or a package below it in :data:`LAYERS`, the order the README's
architecture section states (checked against it below).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

LAYERS = ("errors", "__init__", "protocol", "io", "config", "provenance", "core", "synth", "orb", "prepare",
          "models", "data", "train", "infer", "adapt", "evaluate", "figures", "tables", "experiments", "cli")
"""Bottom first. ``__init__`` is the package's own ``orbsfm/__init__.py``; the others are the
packages and top-level modules of ``orbsfm/``."""


def module_names(package_dir: Path) -> dict[str, Path]:
    """{dotted module name: file} of every module under ``package_dir`` (a package's ``__init__``
    is named by the package)."""
    root = package_dir.parent
    out = {}
    for f in sorted(package_dir.rglob("*.py")):
        parts = f.relative_to(root).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def import_graph(package_dir: Path) -> dict[str, set[str]]:
    """{module: modules of the same package it imports}, every import statement counted."""
    mods = module_names(package_dir)
    top = package_dir.name
    graph: dict[str, set[str]] = {}
    for name, f in mods.items():
        tree = ast.parse(f.read_text(), filename=str(f))
        here = name if f.name == "__init__.py" else name.rpartition(".")[0]
        found: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join(parent + ([node.module] if node.module else []))
                for a in node.names:  # `from pkg import sub` imports the submodule pkg.sub
                    found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base)
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
                  and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                found.add(node.args[0].value)
        graph[name] = {m for m in found if m.split(".")[0] == top and m in mods and m != name}
    return graph


def layer_of(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def upward_imports(graph: dict[str, set[str]], layers: tuple[str, ...]) -> list[str]:
    rank = {layer: i for i, layer in enumerate(layers)}
    return sorted(f"{src} -> {dst} ({layer_of(src)} is below {layer_of(dst)})"
                  for src, dsts in graph.items() for dst in dsts
                  if layer_of(src) != layer_of(dst) and rank[layer_of(src)] < rank[layer_of(dst)])


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_of_the_package_sits_in_a_layer():
    graph = import_graph(REPO / "orbsfm")
    assert len(graph) > 80  # the whole package was read
    unplaced = sorted({layer_of(m) for m in graph} - set(LAYERS))
    assert unplaced == [], f"packages missing from LAYERS: {unplaced}"


def test_no_import_points_up_a_layer():
    assert upward_imports(import_graph(REPO / "orbsfm"), LAYERS) == []


def test_the_package_has_no_import_cycle():
    assert cycles(import_graph(REPO / "orbsfm")) == []


def test_the_readme_states_the_same_layer_order():
    text = (REPO / "README.md").read_text()
    line = text.split("<!-- layers -->\n", 1)[1].splitlines()[0]
    assert tuple(re.findall(r"`([\w_]+)`", line)) == LAYERS


def test_the_checks_find_a_cycle_and_an_upward_import_in_a_package_that_has_them(tmp_path):
    pkg = tmp_path / "toy"
    for sub in ("low", "high"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "low" / "a.py").write_text("from toy.low import b\n")
    (pkg / "low" / "b.py").write_text("def f():\n    from . import a\n    from toy.high.c import g\n")
    (pkg / "high" / "c.py").write_text("import importlib\nimportlib.import_module('toy.low.a')\n")
    graph = import_graph(pkg)
    assert graph["toy.low.a"] == {"toy.low.b"} and graph["toy.low.b"] == {"toy.low.a", "toy.high.c"}
    assert graph["toy.high.c"] == {"toy.low.a"}
    assert cycles(graph) == [["toy.high.c", "toy.low.a", "toy.low.b"]]
    assert upward_imports(graph, ("__init__", "low", "high")) == ["toy.low.b -> toy.high.c (low is below high)"]
