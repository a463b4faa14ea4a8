"""Metrics: closed-form answers, the real devkit's output, pose-file checks, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from orbsfm.cli.main import main
from orbsfm.evaluate.metrics import LENGTHS_M, evaluate, mean_segment_errors, segment_errors
from orbsfm.io.poses import read_pose_file, write_pose_file


def straight(n: int, step: float = 1.0) -> np.ndarray:
    """n poses along the camera's z axis, ``step`` m apart."""
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 2, 3] = step * np.arange(n)
    return T


def yaw(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def expected_segments(n: int) -> list[tuple[int, float]]:
    """(first frame, length) of the devkit's segments on a 1 m/frame straight line of n frames:
    the end frame is first + length + 1 (the first whose path exceeds the length)."""
    return [(f, L) for f in range(0, n, 10) for L in LENGTHS_M if f + int(L) + 1 < n]


# ------------------------------------------------------------- closed-form answers
def test_perfect_prediction_scores_zero():
    gt = straight(1000)
    r = evaluate(gt, gt.copy(), align_mode="none")
    assert r.ate_m == 0 and r.t_err_pct == 0 and r.r_err_deg_per_100m == 0
    assert r.rpe_trans_m == 0 and r.rpe_rot_deg == 0
    assert r.segments == len(expected_segments(1000))


def test_scaled_prediction_translation_error_is_known():
    n = 1000
    gt, pred = straight(n), straight(n, 1.1)
    r = evaluate(gt, pred, align_mode="none")
    segs = expected_segments(n)
    # each segment spans L + 1 m of ground truth; the prediction overshoots it by 10 %
    t = np.mean([0.1 * (L + 1) / L for _, L in segs])
    assert r.segments == len(segs)
    assert r.t_err_pct == pytest.approx(100 * t, rel=1e-12)
    assert r.r_err_deg_per_100m == 0
    assert r.rpe_trans_m == pytest.approx(0.1, rel=1e-12)
    seg = r.per_segment
    assert [(int(f), float(L)) for f, L in zip(seg.first_frame, seg.length)] == segs
    assert np.allclose(seg.speed, [L / (0.1 * (L + 2)) for _, L in segs])
    # the scale is all that is wrong: scale and 7dof alignment remove it exactly
    for mode in ("scale", "7dof"):
        a = evaluate(gt, pred, align_mode=mode)
        assert a.ate_m < 1e-9 and a.t_err_pct < 1e-9 and a.scale == pytest.approx(1 / 1.1)


def test_rotation_drift_rotation_error_is_known():
    """A prediction whose heading drifts by w rad a frame (positions exact): each
    segment of L + 1 frames-apart ends rotated by w (L + 1)."""
    n, w = 900, 1e-4
    gt = straight(n)
    pred = gt.copy()
    for i in range(n):
        pred[i, :3, :3] = yaw(w * i)[:3, :3]
    r = evaluate(gt, pred, align_mode="none")
    segs = expected_segments(n)
    assert r.r_err_deg_per_100m == pytest.approx(np.mean([math.degrees(w * (L + 1) / L) * 100 for _, L in segs]),
                                                 rel=1e-7)
    assert r.rpe_rot_deg == pytest.approx(math.degrees(w), rel=1e-6)


def test_rigid_and_similarity_alignment_recover_a_moved_trajectory():
    rng = np.random.default_rng(0)
    gt = np.tile(np.eye(4), (300, 1, 1))
    for i in range(1, 300):
        step = yaw(0.02 * math.sin(i / 20)) @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1.0], [0, 0, 0, 1]])
        gt[i] = gt[i - 1] @ step
    A = yaw(0.7)
    A[:3, 3] = rng.normal(size=3) * 10
    moved = A @ gt
    assert evaluate(gt, moved, align_mode="6dof").ate_m < 1e-9
    scaled = moved.copy()
    scaled[:, :3, 3] *= 3.0
    assert evaluate(gt, scaled, align_mode="7dof").ate_m < 1e-9
    assert evaluate(gt, scaled, align_mode="6dof").ate_m > 10
    # the re-expression relative to the first frame already removes a rigid move
    assert evaluate(gt, moved, align_mode="none").ate_m < 1e-9


def test_missing_first_frames_are_not_evaluated():
    n = 400
    gt, pred = straight(n), straight(n, 1.1)
    frames = np.arange(5, n)
    r = evaluate(gt, pred[frames], frames, align_mode="none")
    assert r.frames == n - 5
    first = set(int(f) for f in r.per_segment.first_frame)
    assert 0 not in first and 10 in first  # frame 0 is missing; segments still start on the devkit's grid
    full = segment_errors(gt, pred)
    assert len(r.per_segment) == len(full) - sum(1 for f in full.first_frame if f == 0)


def test_short_trajectory_has_no_segment_metric():
    r = evaluate(straight(50), straight(50, 1.2), align_mode="none")
    assert r.segments == 0 and r.t_err_pct is None and r.r_err_deg_per_100m is None
    assert "49.0 m" in r.segment_note
    assert r.rpe_trans_m == pytest.approx(0.2)


def turning(n: int, degrees_a_frame: float) -> np.ndarray:
    """n poses 1 m apart, each turning right by ``degrees_a_frame`` from the one before."""
    T = np.tile(np.eye(4), (n, 1, 1))
    step = yaw(math.radians(degrees_a_frame))
    step[2, 3] = 1.0
    for i in range(1, n):
        T[i] = T[i - 1] @ step
    return T


def test_turn_of_prediction_and_ground_truth_is_reported_unaligned():
    from orbsfm.core.trajectory import constant_velocity

    gt = turning(31, 3.0)  # +90 degrees in 30 steps
    moved = yaw(0.7) @ gt
    moved[:, :3, 3] *= 0.5  # a half-scale copy in another frame
    for mode in ("none", "7dof"):
        r = evaluate(gt, moved, align_mode=mode)
        assert r.turn_gt_deg == pytest.approx(90.0, abs=1e-9) and r.turn_deg == pytest.approx(90.0, abs=1e-9)
        assert r.turn_error_pct == pytest.approx(0.0, abs=1e-9)
    half = turning(31, 1.5)  # learned the speed, half the turn
    assert evaluate(gt, half).turn_error_pct == pytest.approx(50.0, abs=1e-9)
    guess = evaluate(gt, constant_velocity(31))
    assert guess.turn_deg == 0.0 and guess.turn_error_pct == pytest.approx(100.0, abs=1e-9)
    left = evaluate(turning(31, -3.0), constant_velocity(31))
    assert left.turn_gt_deg == pytest.approx(-90.0, abs=1e-9) and left.turn_error_pct == pytest.approx(100.0)
    # no true turn to compare with: the error in % of it is not reported
    s = evaluate(straight(31), turning(31, 1.0))
    assert s.turn_gt_deg == 0.0 and s.turn_deg == pytest.approx(30.0) and s.turn_error_pct is None


def test_turn_runs_over_the_evaluated_frames_only():
    gt = turning(60, 3.0)
    frames = np.concatenate([np.arange(5, 20), np.arange(30, 60)])  # 5 first frames and 20..29 missing
    r = evaluate(gt, gt[frames], frames)
    # successive evaluated frames: the gap 19 -> 30 is one step of 33 degrees
    assert r.turn_gt_deg == pytest.approx(3.0 * (59 - 5), abs=1e-9) and r.turn_deg == pytest.approx(r.turn_gt_deg)


def test_devkit_precision_rounds_path_lengths_to_float32():
    """Path lengths summed in float32 pick a different end frame when a double sum
    lands just past the threshold: the two precisions disagree exactly there."""
    gt = straight(3)
    gt[:, 2, 3] = [0.0, 100.000001, 101.0]  # 100.000001 m is exactly 100 m in float32
    d = segment_errors(gt, gt, precision="double")
    f = segment_errors(gt, gt, precision="devkit")
    assert len(d) == len(f) == 1
    assert d.speed[0] == pytest.approx(100 / (0.1 * 2))  # ends at frame 1
    assert f.speed[0] == pytest.approx(100 / (0.1 * 3))  # ends at frame 2


# ------------------------------------------------------------- the real devkit
def test_devkit_mode_reproduces_the_official_devkit(reference):
    """ORB-SLAM2 on 00-10 (--align none): rows of errors/NN.txt and stats.txt."""
    equal = total = same_text = 0
    segs = []
    for s in range(11):
        gt = read_pose_file(reference / f"kitti_odometry_gt/{s:02d}.txt")
        pred = read_pose_file(reference / f"devkit_orbslam2/poses/{s:02d}.txt")
        dev = np.loadtxt(reference / f"devkit_orbslam2/errors/{s:02d}.txt", ndmin=2)
        for precision in ("devkit", "double"):
            r = evaluate(gt.poses, pred.poses, align_mode="none", precision=precision)
            seg = r.per_segment
            # every per-sequence mean within 0.5 % of the devkit's rows
            assert r.t_err_pct == pytest.approx(dev[:, 2].mean() * 100, rel=5e-3), (s, precision)
            assert r.r_err_deg_per_100m == pytest.approx(math.degrees(dev[:, 1].mean()) * 100, rel=5e-3), (s, precision)
            if precision == "devkit":
                assert len(seg) == len(dev)
                assert (seg.first_frame == dev[:, 0]).all() and (seg.length == dev[:, 3]).all()
                mine = np.stack([seg.r_err, seg.t_err, seg.speed], 1)
                equal += int((np.abs(mine - dev[:, [1, 2, 4]]).max(1) <= 5e-7).sum())
                total += len(dev)
                segs.append(seg)
                # and printed the devkit's way, the very same text
                text = (reference / f"devkit_orbslam2/errors/{s:02d}.txt").read_text().splitlines()
                same_text += sum(a == b for a, b in zip(seg.to_text().splitlines(), text, strict=True))
    assert total == 14567
    assert equal / total >= 0.999, f"{equal} of {total} rows equal"
    assert same_text / total >= 0.999, f"{same_text} of {total} rows print the same"
    t, r = mean_segment_errors(segs, "devkit")
    stats = (reference / "devkit_orbslam2/stats.txt").read_text().split()
    assert (f"{t:f}", f"{r:f}") == tuple(stats)


# ------------------------------------------------------------- pose files and the CLI
def run_cli(*argv: str) -> int:
    return main(["evaluate", *argv])


@pytest.fixture()
def pair(tmp_path):
    gt = straight(300)
    write_pose_file(tmp_path / "gt.txt", gt)
    return tmp_path, gt


def test_cli_json_has_the_documented_keys(pair, capsys):
    tmp, gt = pair
    pred = gt.copy()
    pred[:, :3, 3] *= 0.5
    write_pose_file(tmp / "pred.txt", pred)
    assert run_cli("--gt", str(tmp / "gt.txt"), "--pred", str(tmp / "pred.txt"), "--align", "none", "--json",
                   "--segments", str(tmp / "seg.txt")) == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("ate_m", "t_err_pct", "r_err_deg_per_100m", "rpe_trans_m", "rpe_rot_deg", "turn_deg", "turn_gt_deg",
              "turn_error_pct", "segments"):
        assert k in out
    assert out["turn_deg"] == 0.0 and out["turn_gt_deg"] == 0.0 and out["turn_error_pct"] is None  # straight
    assert out["t_err_pct"] == pytest.approx(50 * np.mean([(L + 1) / L for _, L in expected_segments(300)]), rel=1e-6)
    assert out["rpe_trans_m"] == pytest.approx(0.5, rel=1e-6)
    assert len((tmp / "seg.txt").read_text().splitlines()) == out["segments"]


def test_cli_reads_thirteen_columns_and_reports_null_segments(pair, capsys):
    tmp, gt = pair
    frames = np.arange(3, 60)
    write_pose_file(tmp / "pred13.txt", gt[frames], frames)
    assert run_cli("--gt", str(tmp / "gt.txt"), "--pred", str(tmp / "pred13.txt"), "--json") == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 57 and out["ate_m"] < 1e-6 and out["turn_deg"] == out["turn_gt_deg"] == 0.0
    assert out["t_err_pct"] is None and "no segment" in out["segment_note"]


@pytest.mark.parametrize("mutate, message", [
    (lambda lines: lines[:3] + [" ".join(lines[3].split()[:11])] + lines[4:], "line 4: 11 columns"),
    (lambda lines: lines[:7] + [lines[7].replace(lines[7].split()[3], "nan", 1)] + lines[8:], "line 8: NaN"),
    (lambda lines: lines[:-20], "280 poses, but the ground truth"),
    (lambda lines: lines[:9] + [" ".join(["2"] + lines[9].split()[1:])] + lines[10:], "line 10: not a rotation"),
    (lambda lines: lines[:2] + ["1 2 x"] + lines[3:], "line 3: 3 columns"),
])
def test_bad_pose_files_are_named_with_their_line(pair, capsys, mutate, message):
    tmp, gt = pair
    lines = (tmp / "gt.txt").read_text().splitlines()
    (tmp / "bad.txt").write_text("\n".join(mutate(lines)) + "\n")
    assert run_cli("--gt", str(tmp / "gt.txt"), "--pred", str(tmp / "bad.txt")) == 2
    err = capsys.readouterr().err
    assert str(tmp / "bad.txt") in err and message in err, err


def test_missing_pose_file(tmp_path, capsys):
    write_pose_file(tmp_path / "gt.txt", straight(5))
    assert run_cli("--gt", str(tmp_path / "gt.txt"), "--pred", str(tmp_path / "nope.txt")) == 2
    assert "nope.txt: pose file not found" in capsys.readouterr().err


def test_the_rpe_splits_between_flagged_pairs_and_the_others():
    from orbsfm.evaluate.metrics import evaluate

    gt = np.tile(np.eye(4), (10, 1, 1))
    gt[:, 2, 3] = np.arange(10.0)  # 1 m a frame straight ahead
    pred = gt.copy()
    pred[5:, 0, 3] += 0.1  # the step from frame 4 to 5 goes 0.1 m sideways, every other step is exact
    res = evaluate(gt, pred, align_mode="none", lengths=(5.0,))
    flagged = np.zeros(10, bool)
    flagged[[4, 7]] = True
    split = res.rpe_split(flagged)
    assert split["pairs"] == [2, 7]
    assert split["rpe_trans_m"][0] == pytest.approx(0.05) and split["rpe_trans_m"][1] == pytest.approx(0.0, abs=1e-12)
    assert res.rpe_trans_m == pytest.approx(0.1 / 9)
    assert res.rpe_split(np.zeros(10, bool))["rpe_trans_m"] == [None, pytest.approx(0.1 / 9)]
