"""Does a training run learn? Train on the synthetic default's drives, score unseen routes.

The learning tests (``tests/test_learning_*.py``) and the learning-curve benchmark
(``benchmarks/learning_curve.py``) share this module, so both check the same
thing: a run with the options of ``config/config.yaml``, trained from scratch
on the default's KITTI-raw drives (rendered, prepared and ORB-cached as the
workflow does), then run through inference on odometry routes rendered with
seeds the config does not use. Each route is scored by what a reader of the
tables looks at: ATE after 7-DoF alignment beside the constant-velocity guess,
and the total turn beside the true one.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

# Odometry routes no config renders, 100 frames, each with a turn and a full stop.
VALIDATION_ROUTE_SEEDS = (7001, 7002, 7003)
"""Tuned on: the step count, learning rate, ramp and loss scales of the default were chosen
by their scores here (docs/BENCHMARKS.md, "Learning in minutes")."""
TEST_ROUTE_SEEDS = (8001, 8002, 8006)
"""Scored by the learning test and never tuned on: the first two seeds from 8001 on, and the
first of them that turns right (8001 and 8002 turn left), picked by the world alone."""
ROUTE_SEEDS = {"validation": VALIDATION_ROUTE_SEEDS, "test": TEST_ROUTE_SEEDS}


@dataclass(frozen=True)
class RouteScore:
    """One unseen route, scored.

    Attributes:
        name: the route.
        ate_m, guess_ate_m: ATE (7-DoF) of the prediction and of the constant-velocity guess.
        turn_deg, turn_gt_deg: total turn predicted and true (positive = right).
        forward: mean predicted direction of travel along the camera's z axis (1 = straight ahead).
        climb_m, climb_gt_m: height gained from the first frame to the last, up the first
            camera's -y axis: the prediction's at the truth's scale (times the ratio of the
            path lengths), and the truth's.
    """

    name: str
    ate_m: float
    guess_ate_m: float
    turn_deg: float
    turn_gt_deg: float
    forward: float
    climb_m: float = 0.0
    climb_gt_m: float = 0.0

    @property
    def ate_ratio(self) -> float:
        return self.ate_m / self.guess_ate_m

    @property
    def turn_error(self) -> float:
        """|turn - true turn| / |true turn|."""
        return abs(self.turn_deg - self.turn_gt_deg) / abs(self.turn_gt_deg)

    @property
    def climb_error(self) -> float:
        """|climb - true climb| / |true climb|."""
        return abs(self.climb_m - self.climb_gt_m) / max(abs(self.climb_gt_m), 1e-12)

    def as_dict(self) -> dict[str, Any]:
        return {"route": self.name, "ate_m": round(self.ate_m, 3), "guess_ate_m": round(self.guess_ate_m, 3),
                "ate_ratio": round(self.ate_ratio, 3), "turn_deg": round(self.turn_deg, 1),
                "turn_gt_deg": round(self.turn_gt_deg, 1), "turn_error": round(self.turn_error, 3),
                "forward": round(self.forward, 3), "climb_m": round(self.climb_m, 3),
                "climb_gt_m": round(self.climb_gt_m, 3)}


@dataclass(frozen=True)
class Stores:
    """Prepared and ORB stores: the training drives and the unseen routes."""

    train: list[Path]
    train_orb: list[Path]
    routes: list[tuple[str, Path, Path]]


def _prepare_and_cache(source, root: Path, name: str, config: Mapping[str, Any], keep=None) -> tuple[Path, Path]:
    """Prepare ``source`` into ``root/prepared/NAME.zarr`` and ORB-cache it into ``root/orb/NAME.zarr``."""
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence

    p, o = root / "prepared" / f"{name}.zarr", root / "orb" / f"{name}.zarr"
    prepare_sequence(source, p, (config["prepare"]["width"], config["prepare"]["height"]), keep=keep, progress=False)
    extract_sequence(p, o, OrbParams.from_mapping(config["orb"]), progress=False)
    return p, o


def build_routes(root: Path, config: Mapping[str, Any], held_out_seeds: Sequence[int] = TEST_ROUTE_SEEDS,
                 route_frames: int | None = None, climb: bool = False) -> list[tuple[str, Path, Path]]:
    """Render, prepare and ORB-cache unseen odometry routes under ``root``: (name, prepared, orb) each.

    Args:
        config: a synthetic config, as :func:`build_stores` reads it.
        held_out_seeds: odometry route seeds (100 frames, with a turn and a stop).
        climb: lay each route on its bump-and-grade ground (with ``synthetic.effects.grade``:
            level at the start, then climbing; :func:`orbsfm.synth.terrain.climbing_terrain`).
    """
    from orbsfm.io import kitti_odometry
    from orbsfm.synth import layouts
    from orbsfm.synth.effects import Effects

    syn = config["synthetic"]
    effects = Effects.from_mapping(syn.get("effects"))
    routes = []
    for i, seed in enumerate(held_out_seeds):
        seq = f"{i:02d}"
        drive = layouts.make_drive(seed, route_frames or syn["kitti_odometry"]["frames"], effects=effects, climb=climb)
        layouts.write_kitti_odometry(root / "kitti_odometry", seq, drive, tuple(syn["native_size"]))
        routes.append((f"seed{seed}",) + _prepare_and_cache(kitti_odometry.read_sequence(root / "kitti_odometry", seq, 2),
                                                            root, f"route_{seed}", config))
    return routes


def build_stores(root: Path, config: Mapping[str, Any], held_out_seeds: Sequence[int] = TEST_ROUTE_SEEDS,
                 route_frames: int | None = None, base_dir: Path = Path(".")) -> Stores:
    """Render, prepare and ORB-cache the default's training drives and unseen routes under ``root``.

    Args:
        config: a synthetic config (``config/config.yaml``): its ``synthetic``,
            ``datasets.kitti_raw``, ``prepare`` and ``orb`` sections are used.
        held_out_seeds: odometry route seeds (100 frames, with a turn and a stop).
        base_dir: the folder the config's relative paths (the split lists) are read from.
    """
    from orbsfm.core.splits import moving_frames
    from orbsfm.io import kitti_raw
    from orbsfm.synth import layouts
    from orbsfm.synth.effects import Effects
    from orbsfm.synth.rig import derived_seed

    syn, raw = config["synthetic"], config["datasets"]["kitti_raw"]
    effects = Effects.from_mapping(syn.get("effects"))
    native = tuple(syn["native_size"])
    test = {line.split("#")[0].strip() for line in (Path(base_dir) / raw["test_scenes"]).read_text().splitlines()}
    date = syn["kitti_raw"]["date"]
    raw_root = root / "kitti_raw"
    layouts.write_kitti_raw_calib(raw_root / date, native)
    train, train_orb = [], []
    for number in syn["kitti_raw"]["drives"]:
        drive = f"{date}_drive_{number}"
        if drive in test:
            continue
        cams = [int(c) for c in raw["cameras"]]
        layouts.write_kitti_raw_drive(raw_root / date / f"{drive}_sync",
                                      layouts.make_drive(derived_seed(syn["seed"], "kitti_raw", drive),
                                                         syn["kitti_raw"]["frames"], effects=effects), native, cams)
        for cam in raw["cameras"]:
            src = kitti_raw.read_drive(raw_root, drive, cam)
            p, o = _prepare_and_cache(src, root, f"{drive}_{cam}", config,
                                      moving_frames(src.speed, src.timestamps, raw["min_speed_mps"]))
            train.append(p)
            train_orb.append(o)
    return Stores(train, train_orb, build_routes(root, config, held_out_seeds, route_frames))


def score_routes(pose_net, routes: Sequence[tuple[str, Path, Path]], densify: Mapping[str, Any] | None = None
                 ) -> list[RouteScore]:
    """Predict every route with ``pose_net`` (through :func:`predict_trajectory`) and score it."""
    from orbsfm.core.trajectory import ate, constant_velocity, total_turn
    from orbsfm.protocol import PAPER_ALIGNMENT
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import predict_trajectory
    from orbsfm.io.store import open_prepared

    uses_orb = getattr(pose_net, "uses_orb", True)
    was_training = pose_net.training
    scores = []
    for name, prepared, orb in routes:
        gt = open_prepared(prepared).poses
        pred = predict_trajectory(pose_net, SnippetDataset([prepared], [orb] if uses_orb else None, length=2),
                                  densify_options=dict(densify or {}))
        rel = np.linalg.inv(pred[:-1]) @ pred[1:]
        steps = rel[:, :3, 3]
        forward = float((steps.mean(0) / max(np.linalg.norm(steps, axis=1).mean(), 1e-12))[2])
        length = float(np.linalg.norm(np.diff(gt[:, :3, 3], axis=0), axis=1).sum())
        length_pred = float(np.linalg.norm(steps, axis=1).sum())
        climb = -pred[-1, 1, 3] * length / max(length_pred, 1e-12)  # up is -y; at the truth's scale
        scores.append(RouteScore(name, ate(pred, gt, PAPER_ALIGNMENT), ate(constant_velocity(len(gt)), gt, PAPER_ALIGNMENT),
                                 total_turn(pred), total_turn(gt), forward, float(climb), float(-gt[-1, 1, 3])))
    pose_net.train(was_training)
    return scores


def learning_curve(options, stores: Stores, every: int, out: Path, device: str = "cpu"
                   ) -> Iterator[tuple[int, float, list[RouteScore]]]:
    """Train ``options`` (a :class:`RunOptions`) from scratch; every ``every`` iterations
    yield (iteration, training seconds so far, route scores)."""
    import time

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.train.trainer import Trainer

    trainer = Trainer(options, SnippetDataset(stores.train, stores.train_orb if options.uses_orb else None), None,
                      out, device=device)
    seconds = 0.0
    for stop in range(every, options.iterations + 1, every):
        t0 = time.perf_counter()
        trainer.train(stop_at=stop, progress=False)
        seconds += time.perf_counter() - t0
        trainer.pose_net.swap_weight = 1.0  # as every stage after training sees it
        yield stop, seconds, score_routes(trainer.pose_net, stores.routes, asdict(options.densify))
