"""The project's set-up promises: pins agree everywhere, the CLI imports nothing heavy."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib

import yaml

from conftest import REPO


def _pins_pyproject() -> dict[str, str]:
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    return {d.split("==")[0].lower(): d.split("==")[1] for d in deps}


def test_pyproject_pins_are_exact_and_required_ones_present():
    pins = _pins_pyproject()
    for name in ("torch", "torchvision", "snakemake", "opencv-python-headless", "numpy", "zarr",
                 "h5py", "pykitti", "tqdm", "matplotlib", "pytest"):
        assert name in pins, name
    assert pins["torch"] == "2.14.1" and pins["torchvision"] == "0.29.1"
    assert pins["snakemake"].startswith("9.") and pins["zarr"].startswith("3.")


def test_conda_env_and_lock_carry_the_same_pins():
    pins = _pins_pyproject()
    env = yaml.safe_load((REPO / "envs" / "orbsfm.yaml").read_text())
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    env_pins = {p.split("==")[0].lower(): p.split("==")[1] for p in pip if "==" in p}
    assert env_pins == pins
    lock = {}
    for line in (REPO / "requirements.lock").read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.-]+)==(\S+)$", line)
        if m:
            lock[m.group(1).lower().replace("_", "-")] = m.group(2)
    for name, version in pins.items():
        assert lock.get(name.replace("_", "-")) == version, name


def test_every_rule_file_names_the_conda_env():
    for smk in (REPO / "workflow" / "rules").glob("*.smk"):
        text = smk.read_text()
        n_rules = len(re.findall(r"^\s*rule \w+:", text, re.M))
        assert text.count("conda:") == n_rules - text.count("rule all:"), smk.name
        assert text.count("log:") >= n_rules, smk.name


HEAVY = ("torch", "cv2", "zarr", "numpy", "matplotlib", "snakemake")


def test_cli_help_imports_nothing_heavy():
    """What keeps `orbsfm --help` and the parser fast: neither imports a heavy library. Asserted on
    the imports, not on a time (a busy machine must not fail a test); the time is a benchmark:
    benchmarks/bench_cli_start.py (docs/BENCHMARKS.md, "The test suite")."""
    code = ("import sys; from orbsfm.cli.main import build_parser; build_parser(); "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
    res = subprocess.run([sys.executable, "-X", "importtime", "-m", "orbsfm.cli.main", "--help"],
                         capture_output=True, text=True, check=True)
    assert "usage: orbsfm" in res.stdout and "infer" in res.stdout, res.stdout[:500]
    imported = {line.split("|")[-1].strip() for line in res.stderr.splitlines() if line.startswith("import time:")}
    assert "orbsfm.cli" in imported  # the log is read: the command's own package is in it
    assert not imported & set(HEAVY), sorted(imported & set(HEAVY))
