"""Table build and audit time against the bytes in the provenance chains (docs/BENCHMARKS.md).

    .venv/bin/python benchmarks/bench_table_provenance.py [--frames 250 1000 4000] [--keep DIR]

For each size, a copy of the repository's workflow runs the tiny test world
(`.test/config/config.yaml`) with its KITTI-raw training drives rendered and
prepared at 832x256, ``frames`` frames in all, through Table I (two 1-step
trainings, one test sequence). Then, in the same workspace and one after the
other:

- ``orbsfm table`` as the workflow runs it (digests from the sidecars), three
  times, the fastest kept (the DAG's own first build, which also confirms what
  no job read since Snakemake touched it, is reported from its log),
- the same with ``--rehash`` (every artifact hashed: the behaviour before
  sidecars, the baseline),
- ``orbsfm audit`` (every artifact re-hashed and every recorded input digest
  checked), beside ``cat`` of the same files to /dev/null and ``sha256sum``
  of them (the disk's and the hash's own speed).

The page cache is warm for all of them (the DAG has just written the files):
the ratios compare the work each does, not the disk. Prints one JSON line per
size.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _run(cmd: list[str], cwd: Path, env: dict[str, str]) -> float:
    t = time.perf_counter()
    res = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if res.returncode:
        raise SystemExit(f"{cmd} failed in {cwd}:\n{res.stderr[-3000:]}")
    return time.perf_counter() - t


def _chain_files(prov: dict, work: Path) -> list[Path]:
    files: list[Path] = []
    for p in prov["artifacts"]:
        q = work / p
        files += [f for f in q.rglob("*") if f.is_file()] if q.is_dir() else [q]
    return files


def _table_command(work: Path, env: dict[str, str]) -> list[str]:
    """The table rule's own command line, as Snakemake would run it now."""
    out = subprocess.run(["snakemake", "results/table1.csv", "--cores", "1", "-n", "-p", "-f",
                          "--configfile", "bench.yaml"], cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    line = next(line for line in out.splitlines() if "orbsfm table --config" in line)
    return shlex.split(line[line.index("orbsfm table"):].split(" > ", 1)[0])


def one_size(frames: int, work: Path) -> dict:
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "OMP_NUM_THREADS": "1"}
    shutil.copytree(REPO, work, ignore=shutil.ignore_patterns(
        ".git", ".venv", "data", "prepared", "orb", "models", "predictions", "metrics", "groundtruth",
        "results", "logs", ".snakemake", "__pycache__"))
    cfg = yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())
    cfg["synthetic"]["native_size"] = [832, 256]
    cfg["synthetic"]["kitti_raw"]["frames"] = frames // 2  # drives 0001 and 0005 (0002 is an Eigen test drive)
    cfg["datasets"]["kitti_raw"]["cameras"] = ["02"]
    cfg["prepare"] = {"width": 832, "height": 256, "interpolation": "area"}
    cfg["training"]["defaults"].update(iterations=1, batch_size=1, val_every=1, val_snippets=1)
    (work / "bench.yaml").write_text(yaml.safe_dump(cfg))
    t_dag = _run(["snakemake", "results/table1.csv", "--cores", "2", "--configfile", "bench.yaml"], work, env)
    in_dag = [line for line in (work / "logs" / "tables" / "table1.log").read_text().splitlines()
              if line.startswith("provenance:")]
    table = _table_command(work, env)
    prov = json.loads((work / "results" / "table1.provenance.json").read_text())
    files = _chain_files(prov, work)
    total = sum(f.stat().st_size for f in files)
    t_table = min(_run(table, work, env) for _ in range(3))
    t_rehash = min(_run(table + ["--rehash"], work, env) for _ in range(3))
    t_audit = _run(["orbsfm", "audit", "results/table1.csv", "--quiet-tree"], work, env)
    (work / "files.txt").write_text("\0".join(str(f) for f in files))
    t_cat = _run(["sh", "-c", "xargs -0 cat < files.txt > /dev/null"], work, env)
    t_sha = _run(["sh", "-c", "xargs -0 sha256sum < files.txt > /dev/null"], work, env)
    prepared = sum(f.stat().st_size for f in (work / "prepared").rglob("*") if f.is_file())
    return {"frames_832x256": frames, "artifacts": len(prov["artifacts"]), "files": len(files),
            "prepared_gb": round(prepared / 1e9, 3), "chain_gb": round(total / 1e9, 3), "dag_s": round(t_dag, 1),
            "table_s": round(t_table, 2), "table_rehash_s": round(t_rehash, 2),
            "speed_up": round(t_rehash / t_table, 1), "audit_s": round(t_audit, 2),
            "audit_mb_s": round(total / 1e6 / t_audit), "cat_mb_s": round(total / 1e6 / t_cat),
            "sha256sum_mb_s": round(total / 1e6 / t_sha), "first_build": in_dag[-1] if in_dag else None}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, nargs="+", default=[250, 1000, 4000])
    ap.add_argument("--keep", type=Path, help="leave the workspaces under this folder")
    args = ap.parse_args()
    print(json.dumps({"machine": f"{platform.machine()}, {os.cpu_count()} cores", "python": sys.version.split()[0]}))
    root = args.keep or Path(tempfile.mkdtemp(prefix="orbsfm-bench-table-"))
    try:
        for n in args.frames:
            print(json.dumps(one_size(n, root / f"frames{n}")), flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
