"""Evidence that training learns: trained PoseNets against a constant-velocity guess.

    .venv/bin/python benchmarks/bench_learning.py [--steps 150] [--size 128x64]

Prepares the demo's synthetic KITTI-raw training drives and odometry test
sequences (data/synthetic, from `make demo`) at a small size, trains the
baseline and the attention PoseNet (DepthNet-18, batch 4, Adam 1e-4) for
``--steps`` iterations each, then predicts each odometry sequence's trajectory
and reports ATE after 7-DoF alignment beside the straight-line guess.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--size", default="128x64")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--root", default="data/synthetic")
    args = ap.parse_args()

    import numpy as np
    import torch

    torch.set_num_threads(args.threads)
    from orbsfm.core.splits import moving_frames
    from orbsfm.core.trajectory import ate, constant_velocity
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import predict_trajectory
    from orbsfm.io import kitti_odometry, kitti_raw
    from orbsfm.io.store import open_prepared
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    size = tuple(int(v) for v in args.size.split("x"))
    root = Path(args.root)
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-learn-"))
    orb_params = OrbParams(nlevels=3)
    try:
        train_p, train_o = [], []
        for drive in kitti_raw.list_drives(root / "kitti_raw"):
            if drive.endswith("0002"):
                continue  # the Eigen test drive
            for cam in ("02", "03"):
                src = kitti_raw.read_drive(root / "kitti_raw", drive, cam)
                p, o = tmp / f"{drive}_{cam}.zarr", tmp / f"{drive}_{cam}_orb.zarr"
                prepare_sequence(src, p, size, keep=moving_frames(src.speed, src.timestamps, 1.0), progress=False)
                extract_sequence(p, o, orb_params, progress=False)
                train_p.append(p)
                train_o.append(o)
        tests = []
        for seq in ("00", "01"):
            p, o = tmp / f"odo{seq}.zarr", tmp / f"odo{seq}_orb.zarr"
            prepare_sequence(kitti_odometry.read_sequence(root / "kitti_odometry", seq, 2), p, size, progress=False)
            extract_sequence(p, o, orb_params, progress=False)
            tests.append((seq, p, o))
        res: dict = {"steps": args.steps, "size": args.size, "train_stores": len(train_p)}
        for kind in ("baseline", "attention"):
            opt = RunOptions.from_mapping(dict(posenet=kind, depth_encoder=18, iterations=args.steps, batch_size=4,
                                               num_workers=2, checkpoint_every=10_000, seed=0))
            t0 = time.perf_counter()
            tr = Trainer(opt, SnippetDataset(train_p, train_o), None, tmp / kind, device="cpu")
            tr.train(progress=False)
            res[f"{kind}_train_s"] = round(time.perf_counter() - t0, 1)
            for seq, p, o in tests:
                gt = open_prepared(p).poses
                pred = predict_trajectory(tr.pose_net, SnippetDataset([p], [o], length=2))
                res[f"{kind}_ate_{seq}"] = round(ate(pred, gt, "7dof"), 4)
                res[f"constant_velocity_ate_{seq}"] = round(ate(constant_velocity(len(gt)), gt, "7dof"), 4)
        print(json.dumps(res, indent=2))
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
