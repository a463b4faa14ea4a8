"""What Snakemake's SLURM executor costs per job on the one-node test cluster (docs/SCALING.md).

    .venv/bin/python benchmarks/bench_slurm.py      # as root: starts tests/cluster/slurm_up.sh's cluster

The tiny world's Table I DAG (tests/test_slurm.py's config, no job cancelled)
runs locally with ``--cores 2`` and then through ``--profile
tests/cluster/slurm-profile`` (2 jobs at once, like the 2 local cores), each
in a fresh copy of the workflow. Prints both walls, the job count, and the
overhead per job: (SLURM wall - local wall) x 2 / jobs. Also times one
``sbatch --wait --wrap true`` round trip.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))


def main() -> None:
    import test_slurm as t

    root = Path(tempfile.mkdtemp(prefix="orbsfm-bench-slurm-"))
    res = subprocess.run(["bash", str(t.UP), "start", str(root / "cluster")], capture_output=True, text=True)
    if res.returncode:
        raise SystemExit(res.stderr)
    env = {**__import__("os").environ, "SLURM_CONF": res.stdout.strip().splitlines()[-1]}
    try:
        t0 = time.perf_counter()
        subprocess.run(["sbatch", "--wait", "--wrap", "true", "-o", "/dev/null"], env=env, check=True,
                       capture_output=True)
        round_trip = time.perf_counter() - t0
        walls = {}
        logs = {}
        for name, args in (("local", ("--cores", "2")), ("slurm", ("--profile", str(t.PROFILE)))):
            work = t._copy(root / name)
            t0 = time.perf_counter()
            r = subprocess.run(t._cmd(str(t.RUNNER), work, *args), capture_output=True, text=True,
                               env=t._env(env), cwd=work)
            walls[name] = time.perf_counter() - t0
            if r.returncode:
                raise SystemExit(r.stderr[-3000:])
            logs[name] = r.stderr + r.stdout
        jobs = len(t.SUBMITTED.findall(logs["slurm"]))
        total = int(re.search(r"^total\s+(\d+)$", logs["local"], re.M).group(1))
        print(json.dumps({"jobs": jobs, "jobs_planned": total, "local_s": round(walls["local"], 1),
                          "slurm_s": round(walls["slurm"], 1),
                          "overhead_s_per_job": round((walls["slurm"] - walls["local"]) * 2 / jobs, 1),
                          "sbatch_wait_round_trip_s": round(round_trip, 2)}))
    finally:
        subprocess.run(["bash", str(t.UP), "stop", str(root / "cluster")], capture_output=True)


if __name__ == "__main__":
    main()
