"""Where a trained PoseNet's ATE comes from: each part of its motion swapped for the truth in turn.

    PYTHONPATH=. OMP_NUM_THREADS=1 .venv/bin/python benchmarks/error_budget.py [--posenets baseline attention]
        [--seeds 0] [--jobs 2] [--routes validation|test] [--effects JSON] [--set KEY=VALUE ...]
        [--drives NNNN ...] [--train-drives 8] [--config DOTTED.KEY=VALUE ...]

Renders the default's training drives and three unseen routes
(orbsfm.experiments.learning, as the learning test does), trains each
(PoseNet, seed) from scratch with config/config.yaml's training defaults, and
predicts every route. Each frame-to-frame motion is split into rotation,
direction of travel and distance travelled; the route's ATE (7-DoF, over the
constant-velocity guess) is then recomputed with one part replaced by the
truth's, everything else predicted:

- ``ate_ratio``: as predicted;
- ``true_rotation``: the true rotations with the predicted translations;
- ``true_direction``: the true direction of travel at the predicted distances;
- ``true_sideways`` / ``true_vertical``: the predicted direction with only its sideways (x) or
  vertical (y) part the truth's (the other two rescaled to a unit direction);
- ``true_distance``: the predicted directions at the true distances;
- ``true_stops``: the truth's translation on the frames where the truth is (almost) still
  (moving less than 5 % of the route's fastest frame), the predicted one elsewhere;
- ``flat_distance``: every moving frame at the route's mean predicted distance (the
  PoseNet's sense of speed taken away), the stops as predicted;

so the part whose replacement lowers the ATE most is the part the training has
not learned. Also per route: the spread of the frame-to-frame distance over the
truth's on moving frames (10th, 50th, 90th percentile, at the route's scale),
how much of the true distance a frame the predicted one follows over the moving frames
(``distance_slope``, the least-squares slope, and ``distance_corr``: near 0, the PoseNet
does not sense the speed), the distance predicted while stopped (over the mean moving one; where the route marks
its moving objects, also split by still pairs with a vehicle moving in view, its mask
changing on more than 0.2 % of the frame, and without: ``stopped_distance_traffic`` and
``stopped_distance_clear``, with their frame counts), the per-frame
yaw error (RMS, degrees) and the vertical share of the direction of travel
(mean t_y / mean t_z: below 0 climbs, above 0 sinks; the truth's beside it), and its
lateral share (mean t_x / mean t_z: a PoseNet that travels sideways through a turn), and how
much of each true frame-to-frame rotation and of the sideways and vertical parts of the true
direction of travel the prediction follows on moving frames (``pitch_slope``, ``yaw_slope``,
``roll_slope``, ``lateral_slope``, ``vertical_slope``: least-squares slopes, 1 all of it,
None where the truth has none, as a flat world's pitch and roll).
One JSON line a (PoseNet, seed). ``--train-drives K`` also budgets the first K
training drives (seen in training: a gap between them and the unseen routes is
one of generalisation, not of fitting); ``--drives`` replaces the config's
list of KITTI-raw drives to render and train on (more drives, more variety);
``--climb-routes`` also budgets the same routes laid on their bump-and-grade ground (level at
the start, then climbing: ``orbsfm.synth.terrain.climbing_terrain``) as ``climb:ROUTE``, for
``climb_m`` beside ``climb_gt_m`` (the height gained up the first camera's -y, the prediction at
the truth's scale) on a route that climbs; ``--config`` sets any value of config/config.yaml by
its dotted path (for example
``synthetic.kitti_raw.frames=100 datasets.kitti_raw.min_speed_mps=0``: longer
training drives with their stops kept); ``--keep DIR`` renders into DIR and keeps
it, each route's predicted poses beside it (``DIR/POSENET-SEED/ROUTE.npy``), for a
look afterwards.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import shutil
import tempfile
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
TRAFFIC_SHARE = 0.002  # a still pair "with traffic": moving objects' pixels change on more than 0.2 % of the frame


def compose(rel: np.ndarray) -> np.ndarray:
    """(N-1, 4, 4) frame-to-frame motions -> (N, 4, 4) poses, the first the identity."""
    out = [np.eye(4)]
    for m in rel:
        out.append(out[-1] @ m)
    return np.stack(out)


def follows(pred: np.ndarray, true: np.ndarray) -> float | None:
    """The least-squares slope of ``pred`` on ``true`` (1: follows all of it, 0: none); None
    where the truth does not vary (1e-9 of its unit: a plain world's pitch)."""
    if true.std() < 1e-9:
        return None
    return round(float(np.cov(pred, true)[0, 1] / np.var(true, ddof=1)), 3)


def speed_sense(d_p: np.ndarray, d_g: np.ndarray) -> dict:
    """How much of the true distance a frame the predicted one follows, over moving frames:
    the least-squares slope of predicted on true (1: all of it, 0: none, the PoseNet's
    sense of speed gone) and their correlation; None where either is constant."""
    if d_p.std() < 1e-12 or d_g.std() < 1e-12:
        return {"distance_slope": None, "distance_corr": None}
    return {"distance_slope": follows(d_p, d_g), "distance_corr": round(float(np.corrcoef(d_p, d_g)[0, 1]), 3)}


def rotation_vectors(R: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations -> (N, 3) axis times angle (radians), about the camera's x (pitch),
    y (yaw) and z (roll) axes; exact below 180 degrees."""
    skew = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1) / 2
    sin = np.linalg.norm(skew, axis=1)
    angle = np.arctan2(sin, (np.trace(R, axis1=1, axis2=2) - 1) / 2)
    return skew * np.where(sin > 1e-12, angle / np.maximum(sin, 1e-12), 1.0)[:, None]


def motion_sense(rel_p: np.ndarray, rel_g: np.ndarray, moving: np.ndarray) -> dict:
    """How much of each true frame-to-frame rotation (pitch, yaw, roll) and of the true
    direction of travel's sideways and vertical parts the prediction follows, over moving
    frames (:func:`follows`: 1 all, 0 none, above 1 too much). A PoseNet that confuses a
    rotation with a translation across the view shows a direction slope far from 1 with its
    rotation's close to it, or the other way round."""
    w_p, w_g = rotation_vectors(rel_p[moving, :3, :3]), rotation_vectors(rel_g[moving, :3, :3])
    t_p, t_g = rel_p[moving, :3, 3], rel_g[moving, :3, 3]
    u_p = t_p / np.maximum(np.linalg.norm(t_p, axis=1), 1e-12)[:, None]
    u_g = t_g / np.maximum(np.linalg.norm(t_g, axis=1), 1e-12)[:, None]
    return {"pitch_slope": follows(w_p[:, 0], w_g[:, 0]), "yaw_slope": follows(w_p[:, 1], w_g[:, 1]),
            "roll_slope": follows(w_p[:, 2], w_g[:, 2]), "lateral_slope": follows(u_p[:, 0], u_g[:, 0]),
            "vertical_slope": follows(u_p[:, 1], u_g[:, 1])}


def with_part(unit_p: np.ndarray, unit_g: np.ndarray, axis: int) -> np.ndarray:
    """(N, 3) predicted directions of travel with their ``axis`` part (0 sideways, 1 vertical) the
    truth's, the other two scaled to keep unit length (a still frame's zero direction stays zero)."""
    out = unit_p.copy()
    out[:, axis] = unit_g[:, axis]
    rest = [a for a in range(3) if a != axis]
    norm = np.linalg.norm(unit_p[:, rest], axis=1)
    keep = np.sqrt(np.clip(1 - unit_g[:, axis] ** 2, 0, None)) / np.maximum(norm, 1e-12)
    out[:, rest] = unit_p[:, rest] * keep[:, None]
    return np.where((np.linalg.norm(unit_p, axis=1) > 0)[:, None], out, 0.0)


def budget(pred: np.ndarray, gt: np.ndarray, dynamic: np.ndarray | None = None) -> dict:
    """The error budget of one route (see the module docstring); ``dynamic``, the route's
    (N, H, W) 0/1 mask of moving objects, also splits the still frames' motion by whether
    a vehicle moves in view."""
    from orbsfm.core.trajectory import ate, constant_velocity, relative_yaw_deg
    from orbsfm.protocol import PAPER_ALIGNMENT

    guess = ate(constant_velocity(len(gt)), gt, PAPER_ALIGNMENT)
    rel_p, rel_g = np.linalg.inv(pred[:-1]) @ pred[1:], np.linalg.inv(gt[:-1]) @ gt[1:]
    t_p, t_g = rel_p[:, :3, 3], rel_g[:, :3, 3]
    d_p, d_g = np.linalg.norm(t_p, axis=1), np.linalg.norm(t_g, axis=1)
    scale = d_g.sum() / max(d_p.sum(), 1e-12)
    unit_p = t_p / np.maximum(d_p, 1e-12)[:, None]
    unit_g = t_g / np.maximum(d_g, 1e-12)[:, None]

    def swapped(rotation: np.ndarray, translation: np.ndarray) -> float:
        rel = rel_p.copy()
        rel[:, :3, :3], rel[:, :3, 3] = rotation, translation
        return ate(compose(rel), gt, PAPER_ALIGNMENT) / guess

    moving = d_g > 0.05 * d_g.max()
    ratio = d_p[moving] * scale / d_g[moving]
    yaw_err = relative_yaw_deg(pred) - relative_yaw_deg(gt)
    still_split = {}
    if dynamic is not None:
        changed = np.abs(np.diff(np.asarray(dynamic, dtype=np.float32), axis=0)).reshape(len(d_g), -1).mean(1)
        traffic = changed > TRAFFIC_SHARE
        for key, sel in (("traffic", ~moving & traffic), ("clear", ~moving & ~traffic)):
            share = d_p[sel].mean() / d_p[moving].mean() if sel.any() else None
            still_split[f"stopped_distance_{key}"] = None if share is None else round(float(share), 3)
            still_split[f"stopped_frames_{key}"] = int(sel.sum())
    return {
        "ate_ratio": round(ate(pred, gt, PAPER_ALIGNMENT) / guess, 3),
        "climb_m": round(float(-pred[-1, 1, 3] * scale), 3),  # up the first camera's -y, at the truth's scale
        "climb_gt_m": round(float(-gt[-1, 1, 3]), 3),
        "true_rotation": round(swapped(rel_g[:, :3, :3], t_p), 3),
        "true_direction": round(swapped(rel_p[:, :3, :3], unit_g * d_p[:, None]), 3),
        "true_sideways": round(swapped(rel_p[:, :3, :3], with_part(unit_p, unit_g, 0) * d_p[:, None]), 3),
        "true_vertical": round(swapped(rel_p[:, :3, :3], with_part(unit_p, unit_g, 1) * d_p[:, None]), 3),
        "true_distance": round(swapped(rel_p[:, :3, :3], unit_p * d_g[:, None] / scale), 3),
        "true_stops": round(swapped(rel_p[:, :3, :3], np.where(moving[:, None], t_p, t_g / scale)), 3),
        "flat_distance": round(swapped(rel_p[:, :3, :3],
                                       np.where(moving[:, None], unit_p * d_p[moving].mean(), t_p)), 3),
        **speed_sense(d_p[moving] * scale, d_g[moving]),
        "distance_over_truth_p10_p50_p90": [round(float(v), 2) for v in np.percentile(ratio, [10, 50, 90])],
        "stopped_distance": round(float(d_p[~moving].mean() / d_p[moving].mean()), 3) if (~moving).any() else None,
        "yaw_error_rms_deg": round(float(np.sqrt((yaw_err ** 2).mean())), 3),
        "vertical_share": round(float(t_p[:, 1].mean() / t_p[:, 2].mean()), 3),
        "vertical_share_gt": round(float(t_g[:, 1].mean() / t_g[:, 2].mean()), 3),
        "lateral_share": round(float(t_p[:, 0].mean() / t_p[:, 2].mean()), 3),
        "lateral_share_gt": round(float(t_g[:, 0].mean() / t_g[:, 2].mean()), 3),
        **motion_sense(rel_p, rel_g, moving),
        **still_split,
    }


def _train_and_budget(job: tuple[dict, object, str]) -> dict:
    import time
    from dataclasses import asdict

    import torch

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import predict_trajectory
    from orbsfm.io.store import open_prepared
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    torch.set_num_threads(1)
    values, stores, out, train_drives, climb_routes = job
    opt = RunOptions.from_mapping(values)
    trainer = Trainer(opt, SnippetDataset(stores.train, stores.train_orb if opt.uses_orb else None), None, out,
                      device="cpu")
    t0 = time.perf_counter()
    trainer.train(progress=False)
    seconds = time.perf_counter() - t0
    trainer.pose_net.swap_weight = 1.0  # as every stage after training sees it
    routes = {}
    for prefix, held_out in (("", stores.routes), ("climb:", climb_routes)):
        for name, prepared, orb in held_out:
            pairs = SnippetDataset([prepared], [orb] if opt.uses_orb else None, length=2)
            pred = predict_trajectory(trainer.pose_net, pairs, densify_options=asdict(opt.densify))
            store = open_prepared(prepared)
            routes[prefix + name] = budget(pred, store.poses, None if store.dynamic is None else store.dynamic[:])
            Path(out).mkdir(parents=True, exist_ok=True)
            np.save(Path(out) / f"{prefix.replace(':', '-')}{name}.npy", pred)
    for prepared, orb in list(zip(stores.train, stores.train_orb))[:train_drives]:
        pairs = SnippetDataset([prepared], [orb] if opt.uses_orb else None, length=2)
        pred = predict_trajectory(trainer.pose_net, pairs, densify_options=asdict(opt.densify))
        routes[f"train:{prepared.stem}"] = budget(pred, open_prepared(prepared).poses)
    return {"posenet": opt.posenet, "seed": opt.seed, "iterations": opt.iterations, "train_s": round(seconds, 1),
            "routes": routes}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--posenets", nargs="+", default=["baseline", "attention"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--routes", choices=("validation", "test"), default="validation")
    ap.add_argument("--effects", default=None, metavar="JSON",
                    help="synthetic.effects for the rendered drives and routes (orbsfm/synth/effects.py)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a training default (value parsed as YAML)")
    ap.add_argument("--drives", nargs="+", default=None, metavar="NNNN",
                    help="the KITTI-raw drives to render and train on (default: config/config.yaml's)")
    ap.add_argument("--train-drives", type=int, default=0, metavar="K",
                    help="also budget the first K training drives")
    ap.add_argument("--config", nargs="+", default=[], metavar="DOTTED.KEY=VALUE",
                    help="set a value of config/config.yaml by its dotted path (value parsed as YAML)")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR",
                    help="render and train in DIR and keep it, with each route's predicted poses")
    ap.add_argument("--climb-routes", action="store_true",
                    help="also budget the routes laid on their bump-and-grade ground (needs a grade)")
    args = ap.parse_args()

    from orbsfm.experiments.learning import ROUTE_SEEDS, build_routes, build_stores

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    if args.effects is not None:
        config["synthetic"]["effects"] = json.loads(args.effects)
    if args.drives is not None:
        config["synthetic"]["kitti_raw"]["drives"] = args.drives
    for item in args.config:
        key, _, value = item.partition("=")
        *parents, leaf = key.split(".")
        node = config
        for name in parents:
            node = node[name]
        if leaf not in node:
            raise SystemExit(f"--config {item}: config/config.yaml has no {key}")
        node[leaf] = yaml.safe_load(value)
    over = {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in args.set)}
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    tmp = args.keep or Path(tempfile.mkdtemp(prefix="orbsfm-budget-"))
    try:
        stores = build_stores(tmp, config, ROUTE_SEEDS[args.routes], base_dir=REPO)
        climbs = build_routes(tmp / "climb", config, ROUTE_SEEDS[args.routes], climb=True) if args.climb_routes else []
        jobs = [({**config["training"]["defaults"], **over, "posenet": posenet, "seed": seed,
                  "checkpoint_every": 10**9}, stores, str(tmp / f"{posenet}-{seed}"), args.train_drives, climbs)
                for posenet in args.posenets for seed in args.seeds]
        with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
            for result in pool.imap_unordered(_train_and_budget, jobs):
                print(json.dumps(result), flush=True)
    finally:
        if args.keep is None:
            shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
