"""benchmarks/error_budget.py's split of a route's ATE, on trajectories with exactly known errors."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]


def load_benchmark(name: str):
    """benchmarks/NAME.py as a module (benchmarks/ is no package)."""
    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def error_budget():
    return load_benchmark("error_budget")


def motion(yaw_deg: float, t: np.ndarray) -> np.ndarray:
    """A frame-to-frame motion: a yaw about the camera's y axis, then the translation t."""
    a = np.radians(yaw_deg)
    m = np.eye(4)
    m[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    m[:3, 3] = t
    return m


def route() -> list[np.ndarray]:
    """60 frames: 1 m a frame, a stop (frames 20-29), a 90-degree right turn over frames 35-50."""
    speeds = np.r_[np.ones(20), np.zeros(10), np.ones(29)]
    yaws = np.where((np.arange(59) >= 35) & (np.arange(59) < 50), 6.0, 0.0)
    return [motion(y, [0, 0, s]) for y, s in zip(yaws, speeds)]


def test_the_truth_has_no_error_and_the_swaps_are_exact(error_budget):
    gt = error_budget.compose(route())
    b = error_budget.budget(gt, gt)
    assert b["ate_ratio"] == b["true_rotation"] == b["true_direction"] == b["true_distance"] == b["true_stops"] == 0
    assert b["distance_over_truth_p10_p50_p90"] == [1.0, 1.0, 1.0]
    assert b["stopped_distance"] == 0 and b["yaw_error_rms_deg"] == 0 and b["vertical_share"] == 0


def test_each_part_replaced_by_the_truth_removes_exactly_its_error(error_budget):
    rng = np.random.default_rng(0)
    true = route()
    gt = error_budget.compose(true)
    # wrong distances only (x 0.5-2, and 0.2 m a frame while stopped): the true distances undo it
    factors = rng.uniform(0.5, 2.0, len(true))
    noisy_distance = [motion(np.degrees(np.arctan2(m[0, 2], m[2, 2])),
                            m[:3, 3] * f if m[2, 3] else np.array([0, 0, 0.2])) for m, f in zip(true, factors)]
    b = error_budget.budget(error_budget.compose(noisy_distance), gt)
    assert b["ate_ratio"] > 0.05 and b["true_distance"] < 1e-6
    assert b["true_rotation"] > 0.05 and b["true_direction"] > 0.05 and b["true_stops"] > 0.05
    assert b["stopped_distance"] == pytest.approx(0.2 / np.mean(factors[np.r_[0:20, 30:59]]), rel=0.05)
    assert b["yaw_error_rms_deg"] < 1e-9
    # motion while stopped only (0.2 m a frame): the truth on the still frames undoes it, as the true
    # distances do, and the true directions (a still frame's is none: zero length); true rotations do not
    creeping = [m if m[2, 3] else motion(0.0, [0, 0, 0.2]) for m in true]
    b = error_budget.budget(error_budget.compose(creeping), gt)
    assert b["ate_ratio"] > 0.05 and b["true_stops"] < 1e-6 and b["true_distance"] < 1e-6
    assert b["true_direction"] < 1e-6 and b["true_rotation"] > 0.05
    # wrong yaws only: the true rotations undo it
    noisy_yaw = [motion(np.degrees(np.arctan2(m[0, 2], m[2, 2])) * 0.7, m[:3, 3]) for m in true]
    b = error_budget.budget(error_budget.compose(noisy_yaw), gt)
    assert b["ate_ratio"] > 0.05 and b["true_rotation"] < 1e-6 and b["true_distance"] > 0.05
    assert b["yaw_error_rms_deg"] == pytest.approx(6.0 * 0.3 * np.sqrt(15 / 59), abs=5e-4)  # rounded to 3 places
    # a sinking direction only (10 % of the travel down, +y): the true direction undoes it
    sinking = [motion(np.degrees(np.arctan2(m[0, 2], m[2, 2])),
                      np.array([0, 0.1, 1.0]) / np.hypot(0.1, 1.0) * m[2, 3]) for m in true]
    b = error_budget.budget(error_budget.compose(sinking), gt)
    assert b["true_direction"] < 1e-6 and b["true_distance"] > 0.01
    assert b["true_vertical"] < 1e-6 and b["true_sideways"] == b["ate_ratio"] > 0.01  # its vertical part alone
    assert b["vertical_share"] == pytest.approx(0.1, abs=1e-3) and b["vertical_share_gt"] == 0
    # sideways (30 % of the travel to the right, +x): the lateral share says so, the vertical one does not
    sideways = [motion(np.degrees(np.arctan2(m[0, 2], m[2, 2])),
                       np.array([0.3, 0, 1.0]) / np.hypot(0.3, 1.0) * m[2, 3]) for m in true]
    b = error_budget.budget(error_budget.compose(sideways), gt)
    assert b["lateral_share"] == pytest.approx(0.3, abs=1e-3) and b["lateral_share_gt"] == 0
    assert b["vertical_share"] == 0 and b["true_direction"] < 1e-6
    assert b["true_sideways"] < 1e-6 and b["true_vertical"] == b["ate_ratio"]  # (a lean about y, which the turns
    # share, is a rotation of the whole path: the 7-DoF alignment takes it out, its ATE is 0 too)
    # leaning into the turn only (the trained PoseNets' way): it costs, and the true sideways part undoes it
    leaning = [motion(np.degrees(np.arctan2(m[0, 2], m[2, 2])),
                      (np.array([0.3, 0, 1.0]) / np.hypot(0.3, 1.0) if m[0, 2] else np.array([0, 0, 1.0])) * m[2, 3])
               for m in true]
    b = error_budget.budget(error_budget.compose(leaning), gt)
    assert b["ate_ratio"] > 0.01 and b["true_sideways"] < 1e-6 and b["true_vertical"] == b["ate_ratio"]


def test_the_sense_of_speed_is_measured_by_slope_and_flat_distance(error_budget):
    """A route whose speed changes (0.4-1.6 m a frame, a stop): a PoseNet that follows the true
    distances has slope 1; one that predicts the same distance on every moving frame loses
    nothing more to ``flat_distance``; one halfway between has slope 0.5 exactly."""
    speeds = np.r_[np.linspace(0.4, 1.6, 20), np.zeros(10), np.linspace(1.6, 0.4, 29)]
    yaws = np.where((np.arange(59) >= 35) & (np.arange(59) < 50), 6.0, 0.0)
    true = [motion(y, [0, 0, s]) for y, s in zip(yaws, speeds)]
    gt = error_budget.compose(true)
    b = error_budget.budget(gt, gt)
    assert b["distance_slope"] == 1 and b["distance_corr"] == 1
    assert b["flat_distance"] > 0.05  # taking the sense of speed away costs on this route
    mean = speeds[speeds > 0].mean()
    flat = [motion(y, [0, 0, mean if s else 0.0]) for y, s in zip(yaws, speeds)]
    b = error_budget.budget(error_budget.compose(flat), gt)
    assert b["distance_slope"] is None and b["distance_corr"] is None  # a constant distance follows nothing
    assert b["flat_distance"] == b["ate_ratio"] > 0.05
    half = [motion(y, [0, 0, 0.5 * s + 0.5 * mean if s else 0.0]) for y, s in zip(yaws, speeds)]
    b = error_budget.budget(error_budget.compose(half), gt)
    assert b["distance_slope"] == pytest.approx(0.5, abs=1e-3) and b["distance_corr"] == 1
    assert b["true_distance"] < 1e-6 < b["ate_ratio"] < b["flat_distance"]


def test_the_motion_while_stopped_is_split_by_a_vehicle_moving_in_view(error_budget):
    """The stop of :func:`route` (motions 20-29): a vehicle crosses the view during motions 20-24
    (its mask moves a pixel a frame), then the view is still. A prediction that creeps 0.2 m a
    frame only while the vehicle moves is charged to the traffic pairs alone."""
    true = route()
    dynamic = np.zeros((60, 8, 16), dtype=np.uint8)
    for frame in range(60):
        x = min(max(frame - 20, 0), 5)  # moves over frames 20-25, parked before and after
        dynamic[frame, 2:6, x:x + 4] = 1
    creeping = [motion(0.0, [0, 0, 0.2]) if 20 <= i < 25 else m for i, m in enumerate(true)]
    b = error_budget.budget(error_budget.compose(creeping), error_budget.compose(true), dynamic)
    assert b["stopped_frames_traffic"] == 5 and b["stopped_frames_clear"] == 5
    assert b["stopped_distance_traffic"] == pytest.approx(0.2) and b["stopped_distance_clear"] == 0
    assert b["stopped_distance"] == pytest.approx(0.1)
    assert "stopped_distance_traffic" not in error_budget.budget(error_budget.compose(true), error_budget.compose(true))


def test_kept_runs_bins_the_distance_by_the_true_ones_size(error_budget):
    """benchmarks/kept_runs.py's distance_by_speed: a route at 0.1, 0.3 and 0.5 m a frame; a
    prediction that adds 0.1 m to every frame is, at the route's scale (0.9 / 1.2 of it), 1.5x
    the slow frames, exactly right on the middle ones and 0.9x the fast ones."""
    kept_runs = load_benchmark("kept_runs")
    speeds = np.repeat([0.1, 0.3, 0.5], 10)
    gt = error_budget.compose([motion(0.0, [0, 0, s]) for s in speeds])
    pred = error_budget.compose([motion(0.0, [0, 0, s + 0.1]) for s in speeds])
    assert kept_runs.distance_by_speed([(gt, gt)]) == {"0.02-0.2": 1.0, "0.2-0.36": 1.0, "0.36-1.0": 1.0}
    assert kept_runs.distance_by_speed([(pred, gt)]) == {"0.02-0.2": 1.5, "0.2-0.36": 1.0, "0.36-1.0": 0.9}


def rotation(pitch_deg: float, yaw_deg: float, roll_deg: float) -> np.ndarray:
    """Rz(roll) Ry(yaw) Rx(pitch), camera axes (x right, y down, z forward)."""
    p, y, r = np.radians([pitch_deg, yaw_deg, roll_deg])
    Rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    Ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
    Rz = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_rotation_vectors_are_exact_about_each_axis(error_budget):
    """A rotation about one camera axis by a known angle comes back as that axis times the angle,
    to 1e-12, up to 170 degrees; the identity as zero."""
    for axis, column in (((1, 0, 0), 0), ((0, 1, 0), 1), ((0, 0, 1), 2)):
        for deg in (0.05, 3.0, 45.0, 170.0):
            angles = np.zeros(3)
            angles[column] = deg
            w = error_budget.rotation_vectors(rotation(*angles)[None])[0]
            assert w == pytest.approx(np.radians(deg) * np.asarray(axis, dtype=float), abs=1e-12)
    assert np.abs(error_budget.rotation_vectors(np.eye(3)[None])).max() == 0


def test_each_rotation_and_the_direction_across_the_view_are_followed_or_not(error_budget):
    """A 6-DoF route (pitch, yaw and roll a frame that vary, a sideways and a vertical part of the
    travel that vary): the truth follows itself (every slope 1); a prediction with half the
    pitch, the yaws right, no roll, three times the sideways travel and the vertical part of the
    travel left out has exactly those slopes; a flat route's pitch and roll have none (None). The
    route climbs: the truth's climb is its own, and a prediction at twice its size climbs the same."""
    rng = np.random.default_rng(0)
    n = 60
    pitch, yaw, roll = rng.normal(0, 0.1, n), rng.normal(0, 2.0, n), rng.normal(0, 0.1, n)
    side, up = rng.normal(0, 0.01, n), rng.normal(-0.02, 0.01, n)  # a route that climbs (-y)

    def drive(pitch_k: float, roll_k: float, side_k: float, up_k: float) -> np.ndarray:
        rel = []
        for i in range(n):
            m = np.eye(4)
            m[:3, :3] = rotation(pitch_k * pitch[i], yaw[i], roll_k * roll[i])
            m[:3, 3] = np.array([side_k * side[i], up_k * up[i], 1.0]) * 0.8
            rel.append(m)
        return error_budget.compose(rel)

    gt = drive(1, 1, 1, 1)
    b = error_budget.budget(gt, gt)
    assert [b[k] for k in ("pitch_slope", "yaw_slope", "roll_slope", "lateral_slope", "vertical_slope")] == [1] * 5
    b = error_budget.budget(drive(0.5, 0, 3, 0), gt)
    assert b["pitch_slope"] == pytest.approx(0.5, abs=2e-3) and b["yaw_slope"] == pytest.approx(1, abs=2e-3)
    assert b["roll_slope"] == pytest.approx(0, abs=2e-3)
    # the direction's parts: t / |t|, so three times the sideways part is slightly under 3
    assert b["lateral_slope"] == pytest.approx(3, abs=0.01) and b["vertical_slope"] == pytest.approx(0, abs=1e-3)
    # the climb, up the first camera's -y, at the truth's scale: twice the size climbs the same
    b = error_budget.budget(gt, gt)
    assert b["climb_m"] == b["climb_gt_m"] == pytest.approx(-gt[-1, 1, 3], abs=5e-4) and abs(b["climb_gt_m"]) > 0.01
    twice = gt.copy()
    twice[:, :3, 3] *= 2
    assert error_budget.budget(twice, gt)["climb_m"] == b["climb_gt_m"]
    flat = error_budget.compose([motion(y, [0, 0, 0.8]) for y in yaw])
    b = error_budget.budget(flat, flat)
    assert b["pitch_slope"] is None and b["roll_slope"] is None and b["vertical_slope"] is None
    assert b["yaw_slope"] == 1 and b["lateral_slope"] is None


def test_climb_figure_puts_a_prediction_at_the_truths_scale():
    """benchmarks/climb_figure.py's height_profile: a route 1 m a frame forward and 0.1 m up; a
    prediction at half the size, scaled to the route's length, gains the same height."""
    climb_figure = load_benchmark("climb_figure")
    gt = np.tile(np.eye(4), (11, 1, 1))
    gt[:, 2, 3], gt[:, 1, 3] = np.arange(11), -0.1 * np.arange(11)  # up is -y
    s, h = climb_figure.height_profile(gt)
    assert s[-1] == pytest.approx(10 * np.hypot(1, 0.1)) and h[-1] == pytest.approx(1.0)
    half = gt.copy()
    half[:, :3, 3] *= 0.5
    s2, h2 = climb_figure.height_profile(half, s[-1])
    assert np.allclose(s2, s) and np.allclose(h2, h)


def test_translation_sign_counts_backward_frames_and_the_loss_tells_the_sign_apart():
    """benchmarks/translation_sign.py: its masks on motions with known signs, and its errors on a
    rendered pair with the true depth: the true pose warps best, no translation worse, the
    reversed translation worst."""
    import torch

    from orbsfm.models.geometry import mat2pose_vec
    from orbsfm.synth import layouts, rig
    from orbsfm.synth.render import render, shade

    ts = load_benchmark("translation_sign")
    # t -> t+1 maps camera-t points into t+1: forward travel is -z there
    rel = np.stack([np.linalg.inv(m) for m in (motion(0, [0, 0, 1.0]), motion(2.0, [0, 0, 1.0]),
                                              motion(3.0, [0, 0, 0.1]), motion(0.5, [0, 0, 0.5]))])
    vectors = np.array([[0, 0, -1.0, 0, 0, 0], [0, 0, 0.3, 0, 0, 0], [0, 0, 0.1, 0, 0, 0], [0, 0, 0.2, 0, 0, 0]])
    masks = ts.backward_frames(vectors, rel, turn_deg=1.0)
    assert masks["moving"].tolist() == [True, True, False, True]  # the 0.1 m frame is too slow to count
    assert masks["turning"].tolist() == [False, True, False, False]
    assert masks["backward"].tolist() == [False, True, False, True]

    size = (208, 64)
    drive = layouts.make_drive(seed=12, frames=2)
    T = layouts.camera_poses_odometry(drive)
    K = rig.intrinsics(size)
    shots = [render(drive.world, K, T[i], *size) for i in range(2)]
    frames = torch.stack([torch.from_numpy(shade(r, "clone").astype(np.float32) / 255).permute(2, 0, 1) for r in shots])
    depth = torch.from_numpy(np.where(np.isfinite(shots[0].depth), shots[0].depth, 1000.0).astype(np.float32))
    true = mat2pose_vec(torch.from_numpy(np.linalg.inv(T[1]) @ T[0])[None]).float()
    assert float(true[0, 2]) < -0.3  # the drive moves forward
    e = ts.pair_errors(frames[:1], frames[1:], depth[None, None], true, torch.from_numpy(K).float()[None])[0]
    assert float(e[0]) < 0.04 and float(e[0]) < 0.3 * float(e[2]) and float(e[2]) < 0.8 * float(e[1])
