"""Where the test suite's CPU goes, and when each file ran on which worker.

A pytest plugin, then a summary of what it wrote:

    PYTHONPATH=$PWD/benchmarks ORBSFM_TEST_CPU_DIR=/tmp/cpu PYTEST_ADDOPTS="-p pytest_cpu" bash .ci/run
    .venv/bin/python benchmarks/pytest_cpu.py /tmp/cpu

For every test phase (setup, call, teardown) the plugin records the CPU
seconds of the worker process and of the children it waited for (Snakemake
and its jobs, `orbsfm` commands), from ``getrusage``, the wall time and the
start on the monotonic clock, one JSON file per worker. Jobs run by slurmd
(tests/test_slurm.py's SLURM jobs) or detached by a stand-in ``sbatch`` are
not children of the test and are not counted. The summary prints each file's
CPU and, per worker, the files that ran longer than ``--min-wall`` seconds,
from the first test's start.
"""

from __future__ import annotations

import json
import os
import resource
import time
from pathlib import Path

import pytest

_rows: list[tuple] = []


def _cpu() -> tuple[float, float]:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


def _timed(item, phase: str):
    a, t0 = _cpu(), time.monotonic()
    yield
    b = _cpu()
    _rows.append((item.nodeid, phase, b[0] - a[0], b[1] - a[1], time.monotonic() - t0, t0))


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    yield from _timed(item, "setup")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    yield from _timed(item, "call")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item):
    yield from _timed(item, "teardown")


def pytest_sessionfinish(session):
    if not _rows:
        return
    out = Path(os.environ.get("ORBSFM_TEST_CPU_DIR", "test-cpu"))
    out.mkdir(parents=True, exist_ok=True)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    (out / f"{worker}-{os.getpid()}.json").write_text(json.dumps(_rows))


def summarize(folder: Path, min_wall: float = 15.0) -> None:
    rows = [(f.name.split("-")[0], *r) for f in sorted(folder.glob("*.json")) for r in json.loads(f.read_text())]
    if not rows:
        raise SystemExit(f"{folder}: no records (was the plugin loaded: -p pytest_cpu?)")
    start = min(r[6] for r in rows)
    files: dict[str, float] = {}
    spans: dict[tuple[str, str], list[float]] = {}
    for worker, nodeid, _, own, children, wall, t0 in rows:
        name = nodeid.split("::")[0]
        files[name] = files.get(name, 0.0) + own + children
        span = spans.setdefault((worker, name), [t0 - start, 0.0, 0.0])
        span[0], span[1] = min(span[0], t0 - start), max(span[1], t0 - start + wall)
        span[2] += own + children
    print(f"test CPU {sum(files.values()):.0f} s; the last test ended at {max(s[1] for s in spans.values()):.0f} s")
    for name, cpu in sorted(files.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {cpu:7.1f} s  {name}")
    for (worker, name), (a, b, cpu) in sorted(spans.items(), key=lambda kv: (kv[0][0], kv[1][0])):
        if b - a >= min_wall:
            print(f"{worker:>5} {a:5.0f}-{b:5.0f} s  CPU {cpu:6.1f} s  {name}")


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("--min-wall", type=float, default=15.0)
    args = ap.parse_args()
    summarize(args.folder, args.min_wall)
