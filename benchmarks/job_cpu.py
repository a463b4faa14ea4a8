"""The CPU of every `orbsfm` command a Snakemake run makes, and how much of it is imports.

    .venv/bin/python benchmarks/job_cpu.py WORKDIR -- TARGET ... [--configfile F]

Runs ``python -m snakemake --cores 2 -d WORKDIR ARGS`` with a venv-shaped folder
first: its ``python`` is this venv's, its ``orbsfm`` a wrapper that runs the real
command line in the same process and, at exit, records the process's CPU (user +
system) and which heavy libraries it imported. The workflow puts the folder of
the Python that runs Snakemake first on the jobs' PATH (workflow/rules/common.smk),
so every job goes through the wrapper. Then, per subcommand: jobs, CPU, and the
CPU of a bare ``import`` of the same libraries (median of 3 fresh processes), the
part of each job no work of its own can save.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

HEAVY = ("torch", "torch._dynamo", "zarr", "cv2", "matplotlib")

WRAPPER = """#!{python}
import json, resource, sys, atexit
def _record():
    ru = resource.getrusage(resource.RUSAGE_SELF)
    with open({record!r}, "a") as f:
        f.write(json.dumps({{"argv": sys.argv[1:], "cpu_s": ru.ru_utime + ru.ru_stime,
                            "imported": [m for m in {heavy!r} if m in sys.modules]}}) + "\\n")
atexit.register(_record)
from orbsfm.cli.main import main
sys.argv[0] = "orbsfm"
sys.exit(main())
"""


def venv_shim(folder: Path, record: Path) -> Path:
    """A folder shaped like a venv (pyvenv.cfg, lib, bin/python) whose bin/orbsfm records each run."""
    prefix = Path(sys.prefix)
    (folder / "bin").mkdir(parents=True)
    (folder / "pyvenv.cfg").write_text((prefix / "pyvenv.cfg").read_text())
    (folder / "lib").symlink_to(prefix / "lib")
    python = folder / "bin" / "python"
    python.symlink_to(Path(sys.executable).resolve())
    orbsfm = folder / "bin" / "orbsfm"
    orbsfm.write_text(WRAPPER.format(python=python, record=str(record), heavy=HEAVY))
    orbsfm.chmod(0o755)
    return python


def import_cpu(python: Path, modules: tuple[str, ...], repeats: int = 3) -> float:
    """Median CPU seconds of a fresh process that imports ``modules`` and nothing else."""
    code = ("import resource\n" + "".join(f"import {m}\n" for m in modules)
            + "ru = resource.getrusage(resource.RUSAGE_SELF); print(ru.ru_utime + ru.ru_stime)")
    return statistics.median(float(subprocess.run([str(python), "-c", code], capture_output=True, text=True,
                                                  check=True).stdout) for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("workdir", type=Path)
    ap.add_argument("snakemake_args", nargs=argparse.REMAINDER, help="after --: targets and options")
    args = ap.parse_args()
    extra = args.snakemake_args[1:] if args.snakemake_args[:1] == ["--"] else args.snakemake_args
    with tempfile.TemporaryDirectory() as tmp:
        record = Path(tmp) / "jobs.jsonl"
        python = venv_shim(Path(tmp) / "venv", record)
        env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
        res = subprocess.run([str(python), "-m", "snakemake", "--cores", "2", "-d", str(args.workdir), *extra],
                             env=env, capture_output=True, text=True)
        if res.returncode:
            raise SystemExit(res.stdout[-3000:] + res.stderr[-3000:])
        jobs = [json.loads(line) for line in record.read_text().splitlines()] if record.exists() else []
        by_command: dict[str, list[dict]] = defaultdict(list)
        for job in jobs:
            command = next(a for a in job["argv"] if not a.startswith("-"))
            by_command[command].append(job)
        floors = {mods: import_cpu(python, mods) for mods in {tuple(j["imported"]) for j in jobs}}
    total = sum(j["cpu_s"] for j in jobs)
    imports = sum(floors[tuple(j["imported"])] for j in jobs)
    for command, runs in sorted(by_command.items(), key=lambda kv: -sum(j["cpu_s"] for j in kv[1])):
        cpu = sum(j["cpu_s"] for j in runs)
        floor = sum(floors[tuple(j["imported"])] for j in runs)
        print(json.dumps({"command": command, "jobs": len(runs), "cpu_s": round(cpu, 1),
                          "imports_cpu_s": round(floor, 1), "imports": sorted({m for j in runs for m in j["imported"]})}))
    print(json.dumps({"jobs": len(jobs), "cpu_s": round(total, 1), "imports_cpu_s": round(imports, 1),
                      "import_floors_s": {" ".join(k) or "(none)": round(v, 2) for k, v in floors.items()}}))


if __name__ == "__main__":
    main()
