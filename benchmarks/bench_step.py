"""Training step time of the synthetic default against the previous default, per PoseNet.

    make demo   # (or any run that leaves prepared/kitti_raw and its ORB cache)
    .venv/bin/python benchmarks/bench_step.py [--threads 1] [--steps 10]

Both settings train on the same stores in the same process, one thread:
- "old": full-width ResNet-18 DepthNet and PoseNet, single-scale loss (the
  default before issue 12);
- "new": config/config.yaml's training defaults (quarter width, 4 loss
  scales, mirror-equivariant antisymmetric PoseNet).
Prints seconds a step (median over ``--steps`` after 2 warm-up steps) and the ratio.

``--first-conv``: instead, the new default's ORB PoseNets with their first
convolution over the keypoints only (SparseInputConv2d, as trained) against
the same weights through the dense convolution.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def step_times(options: dict, prepared: list[Path], orb: list[Path], steps: int,
               dense_first_conv: bool = False) -> list[float]:
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.models.encoders import SparseInputConv2d
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    opt = RunOptions.from_mapping({**options, "iterations": 10**6, "checkpoint_every": 10**9, "num_workers": 0})
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(opt, SnippetDataset(prepared, orb if opt.uses_orb else None), None, tmp, device="cpu")
        if dense_first_conv:  # the same arithmetic through nn.Conv2d's dense path
            for module in trainer.pose_net.modules():
                if isinstance(module, SparseInputConv2d):
                    module.max_density = -1.0
        batches = list(trainer._loader(0, steps + 2))
        times = []
        for i, batch in enumerate(batches):
            t0 = time.perf_counter()
            trainer.step(batch)
            trainer.iteration += 1
            if i >= 2:
                times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--first-conv", action="store_true", help="sparse against dense first conv of the ORB PoseNets")
    args = ap.parse_args()

    import torch

    from orbsfm.orb.params import OrbParams, orb_id

    torch.set_num_threads(args.threads)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    prepared = sorted((REPO / "prepared" / "kitti_raw").glob("*.zarr"))
    oid = orb_id(OrbParams.from_mapping(config["orb"]))
    orb = [REPO / "orb" / oid / "kitti_raw" / p.name for p in prepared]
    if not prepared or not all(o.exists() for o in orb):
        raise SystemExit("no prepared/kitti_raw stores with their ORB cache: run `make demo` first")
    new = config["training"]["defaults"]
    old = {"depth_encoder": 18, "batch_size": new["batch_size"], "lr": 1e-4, "seed": 0}
    if args.first_conv:
        for posenet in ("concat", "attention"):
            run = {**new, "posenet": posenet}
            t_dense = statistics.median(step_times(run, prepared, orb, args.steps, dense_first_conv=True))
            t_sparse = statistics.median(step_times(run, prepared, orb, args.steps))
            print(json.dumps({"posenet": posenet, "threads": args.threads, "dense_s_per_step": round(t_dense, 3),
                              "sparse_s_per_step": round(t_sparse, 3), "speed_up": round(t_dense / t_sparse, 2)}),
                  flush=True)
        return
    for posenet in ("baseline", "concat", "attention"):
        t_old = statistics.median(step_times({**old, "posenet": posenet}, prepared, orb, args.steps))
        t_new = statistics.median(step_times({**new, "posenet": posenet}, prepared, orb, args.steps))
        print(json.dumps({"posenet": posenet, "threads": args.threads, "old_s_per_step": round(t_old, 3),
                          "new_s_per_step": round(t_new, 3), "speed_up": round(t_old / t_new, 2)}), flush=True)


if __name__ == "__main__":
    main()
