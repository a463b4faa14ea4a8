"""Does running more CPU-bound processes than cores cost CPU, not only wall time?

    .venv/bin/python benchmarks/bench_concurrency.py [--processes 2 3 5] [--passes 60] [--repeats 2]

Starts P processes at once, each timing ``--passes`` forward and backward passes
of benchmarks/calibrate_cpu.py's small convolutional net on one thread
(``calibrate_cpu.py --process-cpu``: the learning tests' kind of work), and reports the CPU seconds each process spent
(its own ``time.process_time``) and the wall time of the batch, per P; the P
values alternate over ``--repeats`` rounds so that a drifting VM spreads over
all of them. Equal CPU per process at every P: the kernel shares the cores at
no cost, and the number of pytest-xdist workers only moves the order of work.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

CALIBRATE = Path(__file__).resolve().parent / "calibrate_cpu.py"


def batch(processes: int, passes: int) -> tuple[list[float], float]:
    """CPU seconds of each of ``processes`` workers started together, and the batch's wall time."""
    t0 = time.perf_counter()
    cmd = [sys.executable, str(CALIBRATE), "--process-cpu", "--passes", str(passes)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) for _ in range(processes)]
    cpu = [float(p.communicate()[0]) for p in procs]
    return cpu, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--processes", type=int, nargs="+", default=[2, 3, 5])
    ap.add_argument("--passes", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    cpu: dict[int, list[float]] = {p: [] for p in args.processes}
    wall: dict[int, list[float]] = {p: [] for p in args.processes}
    for r in range(args.repeats):
        order = args.processes if r % 2 == 0 else list(reversed(args.processes))
        for p in order:
            c, w = batch(p, args.passes)
            cpu[p] += c
            wall[p].append(w)
    base = statistics.mean(cpu[args.processes[0]])
    for p in args.processes:
        m = statistics.mean(cpu[p])
        print(json.dumps({"processes": p, "cpu_s_per_process": round(m, 2), "cpu_ratio": round(m / base, 3),
                          "wall_s": round(statistics.mean(wall[p]), 2), "passes": args.passes}))


if __name__ == "__main__":
    main()
