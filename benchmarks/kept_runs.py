"""A closer look at the runs that ``error_budget.py --keep DIR`` kept: the predicted distance by
the true one's size, and what a trained PoseNet reads from a still frame set against itself.

    PYTHONPATH=. .venv/bin/python benchmarks/kept_runs.py DIR [DIR ...] [--route 7001]

For each kept run (``DIR/POSENET-SEED``) it prints one JSON line:

- ``distance_by_speed``: over the three routes, the moving frame-to-frame distances binned by
  the true distance (0.02-0.2, 0.2-0.36 and 0.36-1 m a frame; the default's training drives
  never go below 0.36), each bin's median predicted / true at the route's scale;
- ``still_probe``: on ``--route``'s still frames (the truth moves under 5 mm), the PoseNet's
  |translation| over its mean on the route's frames moving over 0.3 m, for the still frame set
  against: the next still frame (``real``), itself with 1 and 2 levels of added noise, itself
  5 % brighter (``gain``), and itself shifted half a pixel down (``shift``, bilinear, border
  padding: a 0.23-degree pitch at 128x64), which a PoseNet that separates rotation from
  translation reads as rotation.

- ``motion_sense``: per route, error_budget.py's slopes of the predicted pitch, yaw and roll
  a frame and of the sideways and vertical parts of the direction of travel on the truth's
  (:func:`error_budget.motion_sense`), and its ATE swaps of the rotations, the direction and its
  sideways and vertical parts (:data:`SENSE`), for runs kept before those columns were added.
- ``climb_routes`` (with ``--climb-routes JSON``, the effects the runs were trained under): the
  validation routes laid on their bump-and-grade ground (rendered once into ``DIR/climb``, at
  config/config.yaml's prepare size: not for runs trained at another), each
  run's checkpoint scored there: ATE / guess, ``climb_m`` beside ``climb_gt_m``, and the pitch
  and vertical slopes (error_budget.py's ``budget``), for runs kept before ``--climb-routes``.

The three bins are this project's synthetic world's; nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

BINS_M = ((0.02, 0.2), (0.2, 0.36), (0.36, 1.0))
SENSE = ("ate_ratio", "true_rotation", "true_direction", "true_sideways", "true_vertical", "pitch_slope",
         "yaw_slope", "roll_slope", "lateral_slope", "vertical_slope")


def relative_distances(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) camera-to-world poses -> (N-1,) frame-to-frame distances."""
    rel = np.linalg.inv(poses[:-1]) @ poses[1:]
    return np.linalg.norm(rel[:, :3, 3], axis=1)


def distance_by_speed(pairs: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, float | None]:
    """Median predicted / true distance a frame per bin of the true one, over (pred, gt) routes,
    each prediction at its route's scale (the truth's length over the prediction's)."""
    ratios: dict[str, list[np.ndarray]] = {f"{lo}-{hi}": [] for lo, hi in BINS_M}
    for pred, gt in pairs:
        d_p, d_g = relative_distances(pred), relative_distances(gt)
        d_p = d_p * d_g.sum() / max(d_p.sum(), 1e-12)
        for lo, hi in BINS_M:
            sel = (d_g >= lo) & (d_g < hi)
            ratios[f"{lo}-{hi}"].append(d_p[sel] / d_g[sel])
    out = {}
    for key, parts in ratios.items():
        r = np.concatenate(parts)
        out[key] = round(float(np.median(r)), 2) if len(r) else None
    return out


def shift_down(frames, dy: float):
    """(B, 3, H, W) frames moved ``dy`` pixels down (bilinear, border padding)."""
    import torch

    b, _, h, w = frames.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32),
                            indexing="ij")
    grid = torch.stack([xs / (w - 1) * 2 - 1, (ys - dy) / (h - 1) * 2 - 1], -1)[None].expand(b, h, w, 2)
    return torch.nn.functional.grid_sample(frames, grid, align_corners=True, padding_mode="border")


def still_probe(checkpoint: Path, prepared: Path) -> dict[str, float] | None:
    """The PoseNet's |translation| on a route's still frames set against altered copies of
    themselves, over its mean on the route's moving frames (module docstring); None for a
    PoseNet that reads ORB (the probe alters pixels only) or a route without still frames."""
    import torch

    from orbsfm.infer.trajectory import load_networks
    from orbsfm.io.store import open_prepared
    from orbsfm.data.snippets import normalize_rgb

    _, pose_net, opt = load_networks(checkpoint)
    if opt.uses_orb:
        return None
    pose_net.eval()
    pose_net.swap_weight = 1.0
    store = open_prepared(prepared)
    frames = torch.from_numpy(store.frames(0, len(store)).astype(np.float32) / 255).permute(0, 3, 1, 2)
    d = relative_distances(store.poses)
    still, moving = np.flatnonzero(d < 0.005), np.flatnonzero(d > 0.3)
    if not len(still) or not len(moving):
        return None

    def size(a, b) -> float:
        with torch.no_grad():
            v = pose_net(torch.cat([normalize_rgb(a), normalize_rgb(b)], 1), None)
        return float(v[:, :3].norm(dim=1).mean())

    ref = size(frames[moving], frames[moving + 1])
    a = frames[still]
    g = torch.Generator().manual_seed(0)
    probes = {
        "real": size(a, frames[still + 1]),
        "noise_1": size(a, (a + torch.randn(a.shape, generator=g) / 255).clamp(0, 1)),
        "noise_2": size(a, (a + 2 * torch.randn(a.shape, generator=g) / 255).clamp(0, 1)),
        "gain": size(a, (a * 1.05).clamp(0, 1)),
        "shift": size(a, shift_down(a, 0.5)),
    }
    return {k: round(v / ref, 3) for k, v in probes.items()}


def climb_routes(root: Path, effects: dict) -> list[tuple[str, Path, Path]]:
    """The validation routes on their bump-and-grade ground under ``root``, rendered once."""
    import yaml

    from orbsfm.experiments.learning import VALIDATION_ROUTE_SEEDS, build_routes

    names = [(f"seed{s}", root / "prepared" / f"route_{s}.zarr", root / "orb" / f"route_{s}.zarr")
             for s in VALIDATION_ROUTE_SEEDS]
    if all(p.exists() and o.exists() for _, p, o in names):
        return names
    config = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    config["synthetic"]["effects"] = effects
    return build_routes(root, config, VALIDATION_ROUTE_SEEDS, climb=True)


def _climb_scores(checkpoint: Path, prepared: Path, orb: Path, budget) -> dict:
    from dataclasses import asdict

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import load_networks, predict_trajectory
    from orbsfm.io.store import open_prepared

    _, pose_net, opt = load_networks(checkpoint)
    pose_net.eval()
    pose_net.swap_weight = 1.0
    pred = predict_trajectory(pose_net, SnippetDataset([prepared], [orb] if opt.uses_orb else None, length=2),
                              densify_options=asdict(opt.densify))
    b = budget(pred, open_prepared(prepared).poses)
    return {k: b[k] for k in ("ate_ratio", "climb_m", "climb_gt_m", "pitch_slope", "vertical_slope", "vertical_share")}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="+", type=Path, help="folders written by error_budget.py --keep")
    ap.add_argument("--route", default="7001", help="the route whose still frames are probed")
    ap.add_argument("--climb-routes", default=None, metavar="JSON",
                    help="the runs' synthetic.effects: also score each on the bump-and-grade validation routes")
    args = ap.parse_args()

    import torch
    from error_budget import budget  # run as a script, benchmarks/ is on the path

    from orbsfm.io.store import open_prepared

    torch.set_num_threads(1)
    for root in args.dirs:
        climbs = [] if args.climb_routes is None else climb_routes(root / "climb", json.loads(args.climb_routes))
        for run in sorted(p for p in root.iterdir() if p.is_dir() and (p / "checkpoint_latest.pt").exists()):
            pairs = [(np.load(f), open_prepared(root / "prepared" / f"route_{f.stem[4:]}.zarr").poses)
                     for f in sorted(run.glob("seed*.npy"))]
            sense = {f.stem[4:]: {k: v for k, v in budget(pred, gt).items() if k in SENSE}
                     for f, (pred, gt) in zip(sorted(run.glob("seed*.npy")), pairs)}
            print(json.dumps({"dir": str(root), "run": run.name, "distance_by_speed": distance_by_speed(pairs),
                              "motion_sense": sense,
                              "climb_routes": {name: _climb_scores(run / "checkpoint_latest.pt", prepared, orb, budget)
                                               for name, prepared, orb in climbs},
                              "still_probe": still_probe(run / "checkpoint_latest.pt",
                                                         root / "prepared" / f"route_{args.route}.zarr")}),
                  flush=True)


if __name__ == "__main__":
    main()
