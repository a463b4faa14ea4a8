"""Learning curve of one PoseNet: test-route ATE and predicted motion every few iterations.

    .venv/bin/python benchmarks/learning_curve.py [--posenet baseline] [--lr 1e-4]
        [--steps 250] [--every 50] [--size 128x64] [--root data/synthetic]

Trains on the demo's synthetic KITTI-raw training drives (``make demo`` first;
the Eigen test drive 0002 is left out), prepared at ``--size`` with ORB at 3
levels. Test routes: three 100-frame odometry sequences rendered here (seeds
100-102: a 90-degree turn, speed changes and a stop each) plus one training
drive. Every ``--every`` iterations it prints, per route, the ATE after 7-DoF
alignment beside the constant-velocity guess, and what the predicted motion
looks like: the correlation of per-frame translation norms with the truth,
the mean direction of travel in the camera frame, and the total yaw.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def motion_stats(pred: np.ndarray, gt: np.ndarray) -> dict:
    rel = lambda T: np.linalg.inv(T[:-1]) @ T[1:]  # camera t+1 in camera t
    rp, rg = rel(pred), rel(gt)
    tp, tg = np.linalg.norm(rp[:, :3, 3], axis=1), np.linalg.norm(rg[:, :3, 3], axis=1)
    yaw = lambda r: float(np.degrees(np.arctan2(r[:, 0, 2], r[:, 2, 2])).sum())
    return {"t_corr": round(float(np.corrcoef(tp, tg)[0, 1]), 3),
            "dir_pred": np.round(rp[:, :3, 3].mean(0) / max(tp.mean(), 1e-12), 2).tolist(),
            "dir_gt": np.round(rg[:, :3, 3].mean(0) / max(tg.mean(), 1e-12), 2).tolist(),
            "yaw_pred_deg": round(yaw(rp), 1), "yaw_gt_deg": round(yaw(rg), 1)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--posenet", default="baseline")
    ap.add_argument("--lr", type=float, default=1e-4)
    ap.add_argument("--steps", type=int, default=250)
    ap.add_argument("--every", type=int, default=50)
    ap.add_argument("--size", default="128x64")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--root", default="data/synthetic")
    args = ap.parse_args()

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
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-curve-"))
    orb_params = OrbParams(nlevels=3)
    uses_orb = args.posenet != "baseline"
    try:
        def prep(src, name, keep=None):
            p, o = tmp / f"{name}.zarr", tmp / f"{name}_orb.zarr"
            prepare_sequence(src, p, size, keep=keep, progress=False)
            extract_sequence(p, o, orb_params, progress=False)
            return p, o

        train_p, train_o = [], []
        for drive in kitti_raw.list_drives(root / "kitti_raw"):
            if drive.endswith("0002"):
                continue  # the Eigen test drive
            for cam in ("02", "03"):
                src = kitti_raw.read_drive(root / "kitti_raw", drive, cam)
                p, o = prep(src, f"{drive}_{cam}", moving_frames(src.speed, src.timestamps, 1.0))
                train_p.append(p)
                train_o.append(o)
        odo = tmp / "odometry"
        routes = []
        for i, seq in enumerate(("00", "01", "02")):
            subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", "synth", "kitti-odometry", "--root",
                            str(odo), "--sequence", seq, "--seed", str(100 + i), "--frames", "100"], check=True)
            routes.append((f"route{seq}",) + prep(kitti_odometry.read_sequence(odo, seq, 2), f"odo{seq}"))
        routes.append(("train_drive", train_p[0], train_o[0]))

        opt = RunOptions.from_mapping(dict(posenet=args.posenet, depth_encoder=18, iterations=args.steps,
                                           batch_size=4, lr=args.lr, num_workers=1, checkpoint_every=10**9,
                                           seed=0))
        trainer = Trainer(opt, SnippetDataset(train_p, train_o if uses_orb else None), None, tmp / "run",
                          device="cpu")
        t0 = time.perf_counter()
        for stop in range(args.every, args.steps + 1, args.every):
            trainer.train(stop_at=stop, progress=False)
            row: dict = {"iteration": stop, "train_s": round(time.perf_counter() - t0)}
            for name, p, o in routes:
                gt = open_prepared(p).poses
                pred = predict_trajectory(trainer.pose_net, SnippetDataset([p], [o] if uses_orb else None, length=2))
                row[name] = {"ate_m": round(ate(pred, gt, "7dof"), 3),
                             "constant_velocity_ate_m": round(ate(constant_velocity(len(gt)), gt, "7dof"), 3),
                             **motion_stats(pred, gt)}
            print(json.dumps(row), flush=True)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
