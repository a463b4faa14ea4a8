"""Is a backward direction of travel the loss's doing, or the training's? For the runs that
``error_budget.py --keep DIR`` kept (``DIR/POSENET-SEED/checkpoint_latest.pt``), on every store
in DIR (the training drives and the routes), the moving frames whose predicted translation
points backwards, and the photometric error of each such pair under the run's own depth.

    PYTHONPATH=. .venv/bin/python benchmarks/translation_sign.py DIR [DIR ...] [--runs baseline-2 ...]

One JSON line per run and group of stores (``train``: the training drives, ``routes``: the
validation or test routes):

- ``moving``: frames whose true frame-to-frame distance exceeds 0.2 m; ``turning``: those of
  them whose true yaw exceeds ``--turn-deg`` (1 degree);
- ``backward``: moving frames whose predicted translation has the wrong forward sign;
  ``backward_turning``: those that turn;
- ``error_predicted`` / ``error_reversed`` / ``error_still``: over the backward frames, the mean
  photometric error (0.15 L1 + 0.85 SSIM, the training loss's, over the pixels that land
  inside the next frame) of frame t against frame t+1 warped by the run's depth of frame t and
  its pose, the same pose with the translation reversed, and with no translation;
  ``reversed_better``: the share of the backward frames where the reversed one is lower.

If the reversed translation is lower, the loss tells the sign apart and the run did not follow
it: the training, not the loss, leaves the frame backwards. Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

MOVING_M = 0.2


def backward_frames(vectors: np.ndarray, rel_true: np.ndarray, turn_deg: float = 1.0) -> dict[str, np.ndarray]:
    """Masks over a sequence's N frame pairs: ``moving`` (true distance over 0.2 m), ``turning``
    (moving, |true yaw| over ``turn_deg``), ``backward`` (moving, the predicted forward sign wrong).

    Args:
        vectors: (N, 6) predicted pose vectors t -> t+1 (:mod:`orbsfm.models.geometry`).
        rel_true: (N, 4, 4) true T(t -> t+1), mapping camera-t points into camera t+1.
    """
    moving = np.linalg.norm(rel_true[:, :3, 3], axis=1) > MOVING_M
    yaw = np.degrees(np.arcsin(np.clip(rel_true[:, 0, 2], -1, 1)))
    return {"moving": moving, "turning": moving & (np.abs(yaw) > turn_deg),
            "backward": moving & (np.sign(vectors[:, 2]) != np.sign(rel_true[:, 2, 3]))}


def pair_errors(targets, refs, depth, vectors, K):
    """(N, 3) photometric errors of each target against its reference warped into it: by
    ``vectors``, by them with the translation reversed, and with no translation.

    Args:
        targets, refs: (N, 3, H, W) in [0, 1] (frames t and t + 1); depth: (N, 1, H, W) of the
        targets; vectors: (N, 6) torch poses t -> t+1; K: (1, 3, 3).
    """
    import torch

    from orbsfm.models.geometry import inverse_warp
    from orbsfm.models.losses import photometric_error

    out = []
    for factor in (1.0, -1.0, 0.0):
        p = vectors.clone()
        p[:, :3] *= factor
        warped, valid, _ = inverse_warp(refs, depth, p, K.expand(len(p), 3, 3))
        err = photometric_error(targets, warped) * valid
        out.append(err.flatten(1).sum(1) / valid.flatten(1).sum(1).clamp(min=1))
    return torch.stack(out, 1)


def score_run(run: Path, stores: list[tuple[str, Path, Path]], turn_deg: float) -> list[dict]:
    import torch

    from orbsfm.data.snippets import SnippetDataset, normalize_rgb
    from orbsfm.infer.trajectory import load_networks, predict_trajectory
    from orbsfm.io.store import open_prepared
    from orbsfm.train.trainer import predict_depths

    depth_net, pose_net, opt = load_networks(run / "checkpoint_latest.pt")
    depth_net.eval()
    pose_net.swap_weight = 1.0  # as every stage after training sees it
    totals: dict[str, dict] = {}
    for group, prepared, orb in stores:
        store = open_prepared(prepared)
        pairs = SnippetDataset([prepared], [orb] if opt.uses_orb else None, length=2)
        vectors = predict_trajectory(pose_net, pairs, densify_options=asdict(opt.densify), full=True).vectors
        rel_true = np.linalg.inv(store.poses[1:]) @ store.poses[:-1]
        masks = backward_frames(vectors, rel_true, turn_deg)
        back = np.flatnonzero(masks["backward"])
        t = totals.setdefault(group, {"moving": 0, "turning": 0, "backward": 0, "backward_turning": 0, "errors": []})
        for key in ("moving", "turning", "backward"):
            t[key] += int(masks[key].sum())
        t["backward_turning"] += int((masks["backward"] & masks["turning"]).sum())
        if len(back):
            frames = torch.from_numpy(np.asarray(store.rgb[:])).permute(0, 3, 1, 2).float() / 255
            with torch.no_grad():
                depth = predict_depths(depth_net, normalize_rgb(frames[back])[None])[0][0]
                errors = pair_errors(frames[back], frames[back + 1], depth, torch.from_numpy(vectors[back]).float(),
                                     torch.from_numpy(np.asarray(store.K)).float()[None]).numpy()
            t["errors"].append(errors)
    rows = []
    for group, t in totals.items():
        kept = t.pop("errors")
        errors = np.concatenate(kept) if kept else np.zeros((0, 3))
        row = {"run": f"{run.parent.name}/{run.name}", "group": group, **t}
        if len(errors):
            row.update({"error_predicted": round(float(errors[:, 0].mean()), 4),
                        "error_reversed": round(float(errors[:, 1].mean()), 4),
                        "error_still": round(float(errors[:, 2].mean()), 4),
                        "reversed_better": round(float((errors[:, 1] < errors[:, 0]).mean()), 3)})
        rows.append(row)
    return rows


def main() -> None:
    import torch

    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--runs", nargs="+", default=None, metavar="POSENET-SEED")
    ap.add_argument("--turn-deg", type=float, default=1.0)
    args = ap.parse_args()
    torch.set_num_threads(1)
    for d in args.dirs:
        stores = [("routes" if p.name.startswith("route_") else "train", p, d / "orb" / p.name)
                  for p in sorted((d / "prepared").glob("*.zarr"))]
        runs = sorted(r.parent for r in d.glob("*-*/checkpoint_latest.pt"))
        for run in runs:
            if args.runs is None or run.name in args.runs:
                for row in score_run(run, stores, args.turn_deg):
                    print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
