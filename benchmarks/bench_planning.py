"""How long Snakemake takes to plan the paper-scale DAG (Tables I-III of config/kitti.yaml).

    .venv/bin/python benchmarks/bench_planning.py [--repeats 3]

Builds the fake KITTI tree of tests/test_scaling.py once (the real folder
names, every file empty: 78 non-test KITTI-raw drives plus the 28 Eigen test
drives, odometry 00-10, vKITTI2 scenes 01 and 20 under three conditions; the
helper in tests/paper_scale.py), then runs the same ``snakemake -n`` as the
test ``--repeats`` times, each from a fresh ``.snakemake`` folder as in a new
clone. Prints, for each run and as medians, the wall seconds and the planner's
CPU seconds (user + sys of the child process: what planning costs on an idle
machine, whatever else shares the cores), and the job count.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from paper_scale import job_counts, make_workdir, timed_plan  # noqa: E402


def plan_once(workdir: Path, configfile: Path) -> tuple[float, float, int]:
    """(wall s, CPU s, jobs) of one ``snakemake -n`` from a fresh .snakemake folder."""
    shutil.rmtree(workdir / ".snakemake", ignore_errors=True)
    res, wall, cpu = timed_plan(workdir, configfile)
    if res.returncode != 0:
        sys.exit(f"bench_planning: snakemake -n failed (exit {res.returncode}):\n{res.stderr[-3000:]}")
    return wall, cpu, job_counts(res.stdout).get("total", 0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="planning runs (default 3)")
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error("--repeats must be at least 1")

    with tempfile.TemporaryDirectory(prefix="bench_planning_") as tmp:
        workdir = Path(tmp)
        configfile = make_workdir(workdir)
        runs = []
        for i in range(args.repeats):
            wall, cpu, jobs = plan_once(workdir, configfile)
            runs.append({"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "jobs": jobs})
            print(f"run {i + 1}/{args.repeats}: {wall:.2f} s wall, {cpu:.2f} s CPU, {jobs} jobs", file=sys.stderr)
    print(json.dumps({"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
                      "runs": runs,
                      "median_wall_s": round(statistics.median(r["wall_s"] for r in runs), 2),
                      "median_cpu_s": round(statistics.median(r["cpu_s"] for r in runs), 2)}, indent=1))


if __name__ == "__main__":
    main()
