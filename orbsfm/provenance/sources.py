"""Which package files a stage runs, so Snakemake reruns it when they change.

Snakemake tracks the code of ``run:``/``script:`` blocks, not the modules a
shell command imports. Each rule lists ``stage_sources(entry)`` as input: the
entry module and every ``orbsfm`` module it imports, transitively (read with
``ast``, nothing is imported). An edit to a shared module reruns every stage
that uses it, and no other.
"""

from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent


def _module_path(module: str) -> Path | None:
    parts = module.split(".")
    if parts[0] != "orbsfm":
        return None
    base = PACKAGE_DIR.joinpath(*parts[1:])
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


@lru_cache(maxsize=None)
def _imports(path: Path) -> frozenset[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found.update(f"{node.module}.{a.name}" for a in node.names)
    return frozenset(m for m in found if m.split(".")[0] == "orbsfm")


@lru_cache(maxsize=None)
def stage_sources(entry: str) -> tuple[str, ...]:
    """Sorted paths (relative to the repository) of ``entry`` and its orbsfm imports.

    Args:
        entry: a module name, e.g. ``orbsfm.cli.prepare``.
    """
    seen: set[Path] = set()
    todo = [entry]
    while todo:
        mod = todo.pop()
        parts = mod.split(".")
        # a module's parent packages run their __init__ too
        for k in range(1, len(parts) + 1):
            path = _module_path(".".join(parts[:k]))
            if path is not None and path not in seen:
                seen.add(path)
                todo.extend(_imports(path))
    root = PACKAGE_DIR.parent
    return tuple(sorted(str(p.relative_to(root)) for p in seen))
