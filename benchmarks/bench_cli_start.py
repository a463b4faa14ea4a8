"""How long `orbsfm --help` takes to start, against a bare Python in the same run.

    .venv/bin/python benchmarks/bench_cli_start.py [--repeats 15]

Every job of the workflow starts `orbsfm`; `--help` is that start with no command
behind it. tests/test_project.py asserts what keeps it short (the parser imports
no heavy library), not a time; this script measures the time. Runs, interleaved,
``--repeats`` fresh processes of each command below and prints, per command, the
median wall and CPU (user + system, from the child's rusage) in seconds, and the
ratio of its wall to the bare interpreter's, as one JSON line:

- ``python -c pass``: the interpreter alone (the baseline);
- ``python -m orbsfm.cli.main --help``;
- ``python -c "import torch"``: what a command that trains or infers adds.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python": [sys.executable, "-c", "pass"],
    "orbsfm --help": [sys.executable, "-m", "orbsfm.cli.main", "--help"],
    "import torch": [sys.executable, "-c", "import torch"],
}


def run_once(cmd: list[str]) -> tuple[float, float]:
    """(wall, CPU) seconds of one fresh process running ``cmd``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True,
                   env={**os.environ, "OMP_NUM_THREADS": "1"})
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    for cmd in COMMANDS.values():  # warm the page cache and the bytecode once
        run_once(cmd)
    samples: dict[str, list[tuple[float, float]]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeats):
        for name, cmd in COMMANDS.items():
            samples[name].append(run_once(cmd))
    base = statistics.median(w for w, _ in samples["python"])
    out = {}
    for name, s in samples.items():
        wall = statistics.median(w for w, _ in s)
        out[name] = {"wall_s": round(wall, 4), "cpu_s": round(statistics.median(c for _, c in s), 4),
                     "x_python": round(wall / base, 2)}
    print(json.dumps({"repeats": args.repeats, **out}))


if __name__ == "__main__":
    main()
