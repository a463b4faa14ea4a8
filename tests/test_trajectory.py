"""Chaining, Umeyama alignment and ATE against exact answers."""

from __future__ import annotations

import numpy as np
import pytest

from orbsfm.core.trajectory import (align, ate, chain, constant_velocity, relative_to_first, relative_yaw_deg,
                                     total_turn, umeyama)
from orbsfm.synth.rig import rigid, rot


def _trajectory(n=30, seed=0):
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        step = rigid(rot("y", rng.normal(0, 0.05)), np.array([rng.normal(0, 0.05), 0.0, 1.0 + rng.normal(0, 0.2)]))
        poses.append(poses[-1] @ step)
    return np.stack(poses)


def test_chain_inverts_relative_poses():
    gt = _trajectory()
    rel = np.stack([np.linalg.inv(gt[i + 1]) @ gt[i] for i in range(len(gt) - 1)])  # T(t -> t+1)
    assert np.allclose(chain(rel), gt, atol=1e-9)


def test_umeyama_recovers_a_similarity_exactly():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(50, 3))
    R = rot("z", 0.4) @ rot("x", -0.2)
    dst = 2.5 * src @ R.T + np.array([1.0, -2.0, 3.0])
    s, R2, t = umeyama(src, dst)
    assert s == pytest.approx(2.5) and np.allclose(R2, R) and np.allclose(t, [1, -2, 3])
    assert umeyama(src, dst, with_scale=False)[0] == 1.0


def test_ate_is_zero_for_a_similar_copy_only_under_7dof():
    gt = _trajectory()
    S = rigid(rot("y", 0.3), np.array([5.0, 0.0, -2.0]))
    pred = S @ gt
    pred[:, :3, 3] *= 0.5  # a monocular prediction at half scale, in another frame
    assert ate(pred, gt, "7dof") < 1e-9
    assert ate(pred, gt, "6dof") > 1.0 and ate(pred, gt, "none") > 1.0
    assert ate(gt, gt, "none") == 0.0


def test_constant_velocity_guess_fits_a_straight_drive_only():
    straight = constant_velocity(20)
    straight[:, 2, 3] *= 1.3
    assert ate(constant_velocity(20), straight, "7dof") < 1e-9
    assert ate(constant_velocity(30), _trajectory(30), "7dof") > 0.1


def _turning(steps: int, degrees_a_step: float) -> np.ndarray:
    """steps + 1 poses: each step turns by the given yaw (camera y axis) and goes 1 m forward."""
    a = np.radians(degrees_a_step)
    step = np.eye(4)
    step[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    step[2, 3] = 1.0
    poses = [np.eye(4)]
    for _ in range(steps):
        poses.append(poses[-1] @ step)
    return np.stack(poses)


def test_total_turn_of_a_right_a_left_and_a_straight_drive_is_exact():
    right = _turning(30, 3.0)
    # the camera (x right, y down, z forward) ends facing its first frame's +x: a right turn
    assert np.allclose(right[-1, :3, 2], [1, 0, 0], atol=1e-12) and right[-1, 0, 3] > 0
    assert total_turn(right) == pytest.approx(90.0, abs=1e-9)
    assert np.allclose(relative_yaw_deg(right), 3.0, atol=1e-12)
    left = _turning(30, -3.0)
    assert np.allclose(left[-1, :3, 2], [-1, 0, 0], atol=1e-12)
    assert total_turn(left) == pytest.approx(-90.0, abs=1e-9)
    assert total_turn(constant_velocity(31)) == 0.0
    assert total_turn(_turning(36, 10.0)) == pytest.approx(360.0, abs=1e-9)  # summed, not wrapped


def test_total_turn_is_alignment_free():
    right = _turning(30, 3.0)
    S = rigid(rot("z", 0.4) @ rot("x", -0.2), np.array([5.0, -1.0, 2.0]))
    S[:3, :3] *= 0.3  # a similarity: rotated, moved and scaled
    assert total_turn(S @ right) == pytest.approx(90.0, abs=1e-9)
    scaled = right.copy()
    scaled[:, :3, 3] *= 4.0  # a monocular prediction at another scale
    assert total_turn(scaled) == pytest.approx(90.0, abs=1e-9)
    with pytest.raises(ValueError, match="at least 2 poses"):
        total_turn(right[:1])
    with pytest.raises(ValueError, match=r"must be \(N, 4, 4\)"):
        relative_yaw_deg(right[:, :3])


def test_align_checks_its_inputs():
    with pytest.raises(ValueError, match="alignment must be one of"):
        align(np.tile(np.eye(4), (3, 1, 1)), np.tile(np.eye(4), (3, 1, 1)), "8dof")
    with pytest.raises(ValueError, match="2 predicted poses for 3"):
        align(np.tile(np.eye(4), (2, 1, 1)), np.tile(np.eye(4), (3, 1, 1)))
    assert np.allclose(relative_to_first(_trajectory())[0], np.eye(4))


def test_predicted_trajectory_of_an_oracle_posenet_is_the_ground_truth(tiny_trees, tmp_path):
    """A PoseNet that outputs the true T(t->t+1) vectors gives back the stored
    trajectory: pins the pair order, the vector's meaning and the chaining."""
    import torch

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import predict_trajectory
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.io.store import open_prepared
    from orbsfm.models.geometry import mat2pose_vec
    from orbsfm.prepare.stage import prepare_sequence

    store = tmp_path / "00.zarr"
    prepare_sequence(read_sequence(tiny_trees["kitti_odometry"], "00", 2), store, (128, 64), progress=False)
    gt = open_prepared(store).poses
    true_rel = np.stack([np.linalg.inv(gt[i + 1]) @ gt[i] for i in range(len(gt) - 1)])
    vectors = mat2pose_vec(torch.from_numpy(true_rel))

    class Oracle(torch.nn.Module):
        uses_orb = False

        def __init__(self):
            super().__init__()
            self.calls = 0

        def forward(self, rgb_pair, orb_pair=None):
            assert rgb_pair.shape[1] == 6 and orb_pair is None
            out = vectors[self.calls : self.calls + len(rgb_pair)].float()
            self.calls += len(rgb_pair)
            return out

    pred = predict_trajectory(Oracle(), SnippetDataset([store], length=2), batch_size=2)
    assert ate(pred, gt, "none") < 1e-4
    assert ate(pred[::-1].copy(), gt, "none") > 0.1  # the order matters
