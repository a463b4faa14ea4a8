"""A training step under glibc's malloc, tcmalloc and jemalloc, and whether the weights agree.

    .venv/bin/python benchmarks/bench_allocator.py --prepared P --orb O [--rounds 3] [--steps 12]

P, O: folders of prepared training stores and their ORB stores (the same names), e.g.
``prepared/kitti_raw`` and ``orb/{orb_id}/kitti_raw`` after ``make demo``, or
``orbsfm.experiments.learning.build_stores``' stores (its ``route_*`` stores are left out).
An allocator is fixed when a
process starts, so every measurement is a fresh process (``LD_PRELOAD``), one per
allocator and PoseNet, the allocators interleaved in each round so that the machine's
drift falls on all alike. Each child trains the default's options for 3 warm-up steps and
``--steps`` more, one thread, and prints the median process CPU time of those steps and a
hash of every weight after them. Prints, per PoseNet and allocator, the median over the
rounds, the ratio to glibc's, and whether the weights hash the same as under glibc.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ALLOCATORS = {"glibc": None, "tcmalloc": "libtcmalloc_minimal.so.4", "jemalloc": "libjemalloc.so.2"}

CHILD = r"""
import hashlib, json, statistics, sys, tempfile, time
from pathlib import Path
import torch, yaml
from orbsfm.data.snippets import SnippetDataset
from orbsfm.train.options import RunOptions
from orbsfm.train.trainer import Trainer
posenet, steps, prepared, orb = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
torch.set_num_threads(1)
defaults = yaml.safe_load(open("config/config.yaml"))["training"]["defaults"]
opt = RunOptions.from_mapping({**defaults, "posenet": posenet, "iterations": 10**6, "checkpoint_every": 10**9})
stores = sorted(p for p in prepared.glob("*.zarr") if not p.name.startswith("route_"))  # routes: not trained on
data = SnippetDataset(stores, [orb / p.name for p in stores] if opt.uses_orb else None)
trainer = Trainer(opt, data, None, tempfile.mkdtemp(), device="cpu")
cpu = []
for i, batch in enumerate(trainer._loader(0, steps + 3)):
    c0 = time.process_time()
    trainer.step(batch)
    trainer.iteration += 1
    if i >= 3:
        cpu.append(time.process_time() - c0)
h = hashlib.sha256()
for p in trainer.parameters:
    h.update(p.detach().numpy().tobytes())
print(json.dumps({"cpu_s": statistics.median(cpu), "weights": h.hexdigest()}))
"""


def loadable(library: str | None) -> bool:
    if library is None:
        return True
    out = subprocess.run(["/sbin/ldconfig", "-p"], capture_output=True, text=True).stdout
    return library in out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prepared", type=Path, required=True)
    ap.add_argument("--orb", type=Path, required=True)
    ap.add_argument("--posenets", nargs="+", default=["baseline", "attention"])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=12)
    args = ap.parse_args()
    present = {k: v for k, v in ALLOCATORS.items() if loadable(v)}
    results: dict[tuple[str, str], list[dict]] = {}
    for _ in range(args.rounds):
        for posenet in args.posenets:
            for name, library in present.items():
                env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
                env.update(OMP_NUM_THREADS="1", PYTHONPATH=str(REPO))
                if library:
                    env["LD_PRELOAD"] = library
                out = subprocess.run([sys.executable, "-c", CHILD, posenet, str(args.steps), str(args.prepared),
                                      str(args.orb)], env=env, cwd=REPO, capture_output=True, text=True, check=True)
                results.setdefault((posenet, name), []).append(json.loads(out.stdout.strip().splitlines()[-1]))
    for posenet in args.posenets:
        base = statistics.median(r["cpu_s"] for r in results[(posenet, "glibc")])
        ref = {r["weights"] for r in results[(posenet, "glibc")]}
        for name in present:
            rows = results[(posenet, name)]
            cpu = statistics.median(r["cpu_s"] for r in rows)
            print(json.dumps({"posenet": posenet, "allocator": name, "cpu_s_per_step": round(cpu, 4),
                              "rounds": [round(r["cpu_s"], 4) for r in rows], "x_glibc": round(cpu / base, 3),
                              "weights_as_glibc": {r["weights"] for r in rows} == ref and len(ref) == 1}), flush=True)


if __name__ == "__main__":
    main()
