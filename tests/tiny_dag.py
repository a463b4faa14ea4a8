"""The workflow's test world (``.test/config/config.yaml``) run end to end, once a session.

Shared by tests/test_workflow.py, which edits and reruns the run's folder, and
tests/test_slurm.py, which compares the SLURM executor's Table I with the
unbroken run's outputs (a copy taken before any test edits the folder): one
local run of the DAG serves both (``tiny_dag`` in conftest.py).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TINY_CONFIG = ".test/config/config.yaml"  # the workflow's test world, runnable by anyone
SYNTH_RULES = ("synth_kitti_raw_calib", "synth_kitti_raw_drive", "synth_kitti_odometry", "synth_vkitti2")
REFERENCE = ("metrics", "models", "predictions", "results")  # what the copy of the unbroken run holds


def snakemake_command(workdir: Path, *args: str, config: str = TINY_CONFIG) -> tuple[list[str], dict[str, str]]:
    """The command line and environment of a Snakemake run in ``workdir``."""
    # --configfile takes several values: keep it last, after the targets
    cmd = [sys.executable, "-m", "snakemake", "-s", str(workdir / "Snakefile"), "-d", str(workdir), *args,
           "--configfile", str(workdir / config)]
    # no venv on the PATH, as when `.venv/bin/snakemake` is typed in a plain shell: the workflow finds `orbsfm`
    venv_bin = str(Path(sys.executable).parent)
    path = os.pathsep.join(p for p in os.environ["PATH"].split(os.pathsep) if p != venv_bin)
    env = {**os.environ, "PATH": path}
    env.pop("VIRTUAL_ENV", None)
    return cmd, env


def snakemake(workdir: Path, *args: str, config: str = TINY_CONFIG) -> subprocess.CompletedProcess:
    cmd, env = snakemake_command(workdir, *args, config=config)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=workdir)


def copy_workflow(wd: Path, *extra: str) -> Path:
    """The workflow, its configs and the package copied to ``wd`` (and ``extra`` folders)."""
    for name in ("config", "workflow", "envs", "orbsfm", ".test", *extra):
        shutil.copytree(REPO / name, wd / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "Snakefile", wd / "Snakefile")
    return wd


def held_log(wd: Path) -> Path | None:
    """The job log under ``wd/logs`` of a writer held by ``ORBSFM_HOLD_BEFORE_RENAME``, or None."""
    for log in (wd / "logs").rglob("*.log"):
        try:
            if "orbsfm: holding" in log.read_text(errors="replace"):
                return log
        except OSError:
            continue
    return None


def build(wd: Path, reference: Path) -> None:
    """Copy the workflow and package to ``wd`` (so tests may edit its sources) and run it: the
    rendered downloads first, then, with them read-only (a user's shared KITTI copy), the rest;
    then copy the run's outputs (:data:`REFERENCE`) to ``reference``, times kept.

    The downloads are writable again after: here they are rule outputs, and Snakemake refuses
    even to plan a rerun of a write-protected output (the tests that edit the renderer plan one).
    """
    from conftest import read_only

    for folder in (wd, reference):  # a build that failed in another worker of the session
        shutil.rmtree(folder, ignore_errors=True)
    wd.mkdir(parents=True)
    copy_workflow(wd)
    res = snakemake(wd, "--cores", "2", "--until", *SYNTH_RULES)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    data = wd / "data"
    before = sorted((str(p.relative_to(data)), p.stat().st_mtime_ns) for p in data.rglob("*"))
    with read_only(data) as enforced:
        if enforced:
            with pytest.raises(OSError):
                (data / "written_by_the_test").write_text("x")
        res = snakemake(wd, "--cores", "2")
        assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    after = sorted((str(p.relative_to(data)), p.stat().st_mtime_ns) for p in data.rglob("*"))
    assert after == before, "the run changed its read-only downloads"
    for name in REFERENCE:
        shutil.copytree(wd / name, reference / name, symlinks=True)
