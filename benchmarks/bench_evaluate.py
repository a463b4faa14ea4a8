"""Speed of ``orbsfm.evaluate`` against a per-segment Python loop.

    .venv/bin/python benchmarks/bench_evaluate.py [--sequence 00] [--repeats 5]

Reads the real ground truth and ORB-SLAM2 trajectory of one odometry sequence
from ``$ORBSFM_REFERENCE_DIR`` (files parsed once, outside the timings), then
times, on the same poses in the same process:

- baseline: every metric computed the way kitti-odom-eval's ``KittiEvalOdom``
  does it (Python dicts of 4x4 poses, a Python loop over first frames and
  lengths, a linear scan for each segment's last frame, per-pose alignment and
  per-pair RPE), re-implemented here from its algorithm;
- orbsfm: ``evaluate(gt, pred, align_mode="7dof")``, both precisions.

Both compute ATE, Trans./Rot. err. and RPE with 7-DoF alignment; the script
checks that they agree before it reports the times.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np


def loop_evaluate(gt_list: list[np.ndarray], pred_list: list[np.ndarray]) -> dict[str, float]:
    """kitti-odom-eval's algorithm, one Python step per pose and per segment."""
    poses_gt = {i: p for i, p in enumerate(gt_list)}
    poses_pred = {i: p for i, p in enumerate(pred_list)}
    idx0 = sorted(poses_pred)[0]
    g0, p0 = np.linalg.inv(poses_gt[idx0]), np.linalg.inv(poses_pred[idx0])
    for k in poses_pred:
        poses_pred[k] = p0 @ poses_pred[k]
        poses_gt[k] = g0 @ poses_gt[k]
    # 7-DoF Umeyama on positions
    xyz_gt = np.array([poses_gt[k][:3, 3] for k in sorted(poses_pred)]).T
    xyz_pr = np.array([poses_pred[k][:3, 3] for k in sorted(poses_pred)]).T
    mu_x, mu_y = xyz_pr.mean(1, keepdims=True), xyz_gt.mean(1, keepdims=True)
    n = xyz_pr.shape[1]
    sig = ((xyz_pr - mu_x) ** 2).sum() / n
    U, D, Vt = np.linalg.svd((xyz_gt - mu_y) @ (xyz_pr - mu_x).T / n)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    c = np.trace(np.diag(D) @ S) / sig
    t = mu_y[:, 0] - c * R @ mu_x[:, 0]
    A = np.eye(4)
    A[:3, :3], A[:3, 3] = R, t
    for k in poses_pred:
        poses_pred[k][:3, 3] *= c
        poses_pred[k] = A @ poses_pred[k]
    # trajectory distances
    frames = sorted(poses_gt)
    dist = [0.0]
    for i in range(len(frames) - 1):
        d = poses_gt[frames[i]][:3, 3] - poses_gt[frames[i + 1]][:3, 3]
        dist.append(dist[i] + float(np.sqrt((d ** 2).sum())))
    errs = []
    for first in range(0, len(poses_gt), 10):
        for length in (100, 200, 300, 400, 500, 600, 700, 800):
            last = -1
            for i in range(first, len(dist)):
                if dist[i] > dist[first] + length:
                    last = i
                    break
            if last == -1 or last not in poses_pred or first not in poses_pred:
                continue
            dg = np.linalg.inv(poses_gt[first]) @ poses_gt[last]
            dp = np.linalg.inv(poses_pred[first]) @ poses_pred[last]
            e = np.linalg.inv(dp) @ dg
            r = np.arccos(max(min(0.5 * (e[0, 0] + e[1, 1] + e[2, 2] - 1.0), 1.0), -1.0))
            errs.append((r / length, float(np.linalg.norm(e[:3, 3])) / length))
    ate = float(np.sqrt(np.mean([((poses_gt[k][:3, 3] - poses_pred[k][:3, 3]) ** 2).sum() for k in poses_pred])))
    rt, rr = [], []
    keys = sorted(poses_pred)
    for a, b in zip(keys[:-1], keys[1:]):
        rel = np.linalg.inv(np.linalg.inv(poses_gt[a]) @ poses_gt[b]) @ (np.linalg.inv(poses_pred[a]) @ poses_pred[b])
        rt.append(float(np.linalg.norm(rel[:3, 3])))
        rr.append(np.arccos(max(min(0.5 * (rel[0, 0] + rel[1, 1] + rel[2, 2] - 1.0), 1.0), -1.0)))
    return {"ate_m": ate, "t_err_pct": 100 * float(np.mean([e[1] for e in errs])),
            "r_err_deg_per_100m": float(np.degrees(np.mean([e[0] for e in errs])) * 100),
            "rpe_trans_m": float(np.mean(rt)), "rpe_rot_deg": float(np.degrees(np.mean(rr))), "segments": len(errs)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sequence", default="00")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--reference", default=os.environ.get("ORBSFM_REFERENCE_DIR", "../shared/reference"))
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    from orbsfm.evaluate.metrics import evaluate
    from orbsfm.io.poses import read_pose_file

    ref = Path(args.reference)
    gt = read_pose_file(ref / "kitti_odometry_gt" / f"{args.sequence}.txt").poses
    pred = read_pose_file(ref / "devkit_orbslam2" / "poses" / f"{args.sequence}.txt").poses

    def timed(fn):
        ts, out = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out = fn()
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)), out

    t_loop, ref_out = timed(lambda: loop_evaluate(list(gt.copy()), list(pred.copy())))
    t_dbl, res = timed(lambda: evaluate(gt, pred, align_mode="7dof"))
    t_dev, _ = timed(lambda: evaluate(gt, pred, align_mode="7dof", precision="devkit"))
    mine = res.to_dict()
    for k, v in ref_out.items():
        assert abs(mine[k] - v) <= 1e-9 * max(1.0, abs(v)), (k, mine[k], v)
    print(json.dumps({"sequence": args.sequence, "poses": len(gt), "segments": res.segments,
                      "loop_ms": round(1e3 * t_loop, 1), "orbsfm_double_ms": round(1e3 * t_dbl, 2),
                      "orbsfm_devkit_ms": round(1e3 * t_dev, 2), "speedup_double": round(t_loop / t_dbl, 1),
                      "speedup_devkit": round(t_loop / t_dev, 1),
                      "metrics": {k: round(v, 6) for k, v in ref_out.items()}}, indent=2))


if __name__ == "__main__":
    main()
