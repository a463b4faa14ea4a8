"""Trajectories: chaining relative poses, Umeyama alignment, ATE, total turn (pure numpy).

Convention: poses are (N, 4, 4) camera-to-world; a relative pose T(t->t+1)
maps points of camera t into camera t+1, and the chain is
G(t+1) = G(t) @ inv(T(t->t+1)) with G(0) = I (DESIGN.md section 8).
"""

from __future__ import annotations

import numpy as np

from orbsfm.errors import InvalidValueError
from orbsfm.protocol import ALIGNMENTS, PAPER_ALIGNMENT


def chain(relative: np.ndarray) -> np.ndarray:
    """(N-1, 4, 4) relative poses -> (N, 4, 4) camera-to-world, first = identity."""
    relative = np.asarray(relative, dtype=np.float64)
    if relative.ndim != 3 or relative.shape[1:] != (4, 4):
        raise InvalidValueError(f"relative poses must be (N-1, 4, 4), got {relative.shape}")
    out = np.tile(np.eye(4), (len(relative) + 1, 1, 1))
    for i, T in enumerate(relative):
        out[i + 1] = out[i] @ np.linalg.inv(T)
    return out


def relative_to_first(poses: np.ndarray) -> np.ndarray:
    """Re-express (N, 4, 4) poses in the frame of the first one."""
    poses = np.asarray(poses, dtype=np.float64)
    return np.linalg.inv(poses[0]) @ poses


def umeyama(src: np.ndarray, dst: np.ndarray, with_scale: bool = True) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity with dst ~ s R src + t (Umeyama 1991).

    Args:
        src, dst: (N, 3) corresponding points.

    Returns:
        (s, R (3, 3), t (3,)); s = 1 without scale.
    """
    src, dst = np.asarray(src, np.float64), np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise InvalidValueError(f"src and dst must both be (N, 3), got {src.shape} and {dst.shape}")
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    var_s = (xs ** 2).sum() / len(src)
    s = float(np.trace(np.diag(D) @ S) / var_s) if with_scale and var_s > 0 else 1.0
    return s, R, mu_d - s * R @ mu_s


def fit_alignment(pred: np.ndarray, gt: np.ndarray, mode: str = PAPER_ALIGNMENT) -> tuple[float, np.ndarray, np.ndarray]:
    """(s, R, t) with gt ~ s R pred + t on (N, 3) positions, for an alignment mode.

    none: (1, I, 0); scale: the least-squares factor alone; 6dof: Umeyama
    without scale; 7dof: Umeyama similarity (the paper's protocol).
    """
    if mode not in ALIGNMENTS:
        raise InvalidValueError(f"alignment must be one of {ALIGNMENTS}, got {mode!r}")
    if mode == "none":
        return 1.0, np.eye(3), np.zeros(3)
    if mode == "scale":
        return float((pred * gt).sum()) / max(float((pred * pred).sum()), 1e-12), np.eye(3), np.zeros(3)
    return umeyama(pred, gt, with_scale=mode == "7dof")


def align(pred: np.ndarray, gt: np.ndarray, mode: str = PAPER_ALIGNMENT) -> np.ndarray:
    """Prediction aligned to ground truth (both re-expressed relative to their first frame).

    The positions are mapped by ``fit_alignment``'s (s, R, t), the rotations by R.
    """
    pred, gt = relative_to_first(pred), relative_to_first(gt)
    if len(pred) != len(gt):
        raise InvalidValueError(f"{len(pred)} predicted poses for {len(gt)} ground-truth poses")
    s, R, t = fit_alignment(pred[:, :3, 3], gt[:, :3, 3], mode)
    out = pred.copy()
    out[:, :3, :3] = R @ pred[:, :3, :3]
    out[:, :3, 3] = s * pred[:, :3, 3] @ R.T + t
    return out


def ate(pred: np.ndarray, gt: np.ndarray, mode: str = PAPER_ALIGNMENT) -> float:
    """Absolute trajectory error: RMSE of position differences after ``align``."""
    a = align(pred, gt, mode)
    d = a[:, :3, 3] - relative_to_first(gt)[:, :3, 3]
    return float(np.sqrt((d ** 2).sum(1).mean()))


def constant_velocity(n: int) -> np.ndarray:
    """The straight-line guess: n poses 1 m apart along the camera's forward axis."""
    out = np.tile(np.eye(4), (n, 1, 1))
    out[:, 2, 3] = np.arange(n, dtype=np.float64)
    return out


def relative_yaw_deg(poses: np.ndarray) -> np.ndarray:
    """(N-1,) yaw in degrees of each relative pose inv(T_t) @ T_{t+1} of (N, 4, 4) poses.

    yaw = atan2(R[0, 2], R[2, 2]) of the relative rotation: the heading change
    about the camera's y axis (x right, y down, z forward), positive turning right.
    """
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise InvalidValueError(f"poses must be (N, 4, 4), got {poses.shape}")
    # the rotation block of inv(T_t) @ T_{t+1} is inv(R_t) @ R_{t+1}; translations do not enter
    R = np.linalg.inv(poses[:-1, :3, :3]) @ poses[1:, :3, :3]
    return np.degrees(np.arctan2(R[:, 0, 2], R[:, 2, 2]))


def total_turn(poses: np.ndarray) -> float:
    """Total turn of a trajectory in degrees: the sum of ``relative_yaw_deg`` (positive = right).

    Alignment-free: a global rigid or similarity transform S of the trajectory
    leaves every inv(S T_t) @ (S T_{t+1}) rotation unchanged. Each step's yaw
    lies in (-180, 180], so a step of the trajectory must turn less than half a turn.
    """
    if len(poses) < 2:
        raise InvalidValueError(f"a turn needs at least 2 poses, got {len(poses)}")
    return float(relative_yaw_deg(poses).sum())
