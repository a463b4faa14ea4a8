"""The synthetic vehicle's sensor rig and its KITTI-style calibration.

Values are KITTI-like (focal length, baselines, lever arms) but our own; the
calibration files written from them are read back through pykitti, and the
cameras are rendered at exactly the poses pykitti will compute.

Frames: the renderer's world is x east, y down, z north (ground y = 0). OXTS
poses live in East-North-Up; ``M_ENU_WORLD`` maps world vectors to ENU.
"""

from __future__ import annotations

import zlib

import numpy as np

NATIVE_SIZE = (1242, 375)
# Rectified intrinsics at NATIVE_SIZE (KITTI 2011_09_26-like).
FOCAL = 721.5377
PRINCIPAL = (609.5593, 172.854)
# Camera offsets along x in the rectified cam0 frame: p_camN = p_cam0 + [t_N, 0, 0].
CAMERA_X_OFFSET = {0: 0.0, 1: -0.537, 2: 0.06, 3: -0.47}
VKITTI2_K = (725.0087, 725.0087, 620.5, 187.0)  # fx fy cx cy at 1242x375
VKITTI2_BASELINE = 0.532725
# vehicle (x right, y down, z forward) <- rectified cam0; the camera looks along the car
CAMERA_HEIGHT_M = 1.65

M_ENU_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def rot(axis: str, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def intrinsics(size: tuple[int, int] = NATIVE_SIZE) -> np.ndarray:
    """(3, 3) rectified K for an image of ``size`` (scaled from NATIVE_SIZE)."""
    sx, sy = size[0] / NATIVE_SIZE[0], size[1] / NATIVE_SIZE[1]
    return np.array([[FOCAL * sx, 0, (PRINCIPAL[0] + 0.5) * sx - 0.5],
                     [0, FOCAL * sy, (PRINCIPAL[1] + 0.5) * sy - 0.5],
                     [0, 0, 1.0]])


def projection(size: tuple[int, int], camera: int) -> np.ndarray:
    """(3, 4) P_rect of camera N: K [I | (t_N, 0, 0)]."""
    K = intrinsics(size)
    P = np.zeros((3, 4))
    P[:, :3] = K
    P[0, 3] = K[0, 0] * CAMERA_X_OFFSET[camera]
    return P


# KITTI-raw extrinsics: unrectified cam0 <- velodyne, velodyne <- IMU.
R_RECT_00 = rot("y", 0.004) @ rot("x", -0.006)
T_CAM0UNRECT_VELO = rigid(np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]) @ rot("z", 0.003),
                          np.array([-0.004, -0.076, -0.272]))
T_VELO_IMU = rigid(rot("z", 0.0008), np.array([-0.81, 0.32, -0.80]))


def T_cam_imu(camera: int, size: tuple[int, int] = NATIVE_SIZE) -> np.ndarray:
    """(4, 4) IMU -> rectified camera N, composed as pykitti composes it."""
    TN = np.eye(4)
    TN[0, 3] = CAMERA_X_OFFSET[camera]
    R = np.eye(4)
    R[:3, :3] = R_RECT_00
    return TN @ R @ T_CAM0UNRECT_VELO @ T_VELO_IMU


def imu_height() -> float:
    """IMU height above the ground that puts rectified cam0 at CAMERA_HEIGHT_M."""
    cam0_in_imu = np.linalg.inv(T_cam_imu(0))[:3, 3]  # IMU frame: x forward, y left, z up
    return CAMERA_HEIGHT_M - cam0_in_imu[2]


def derived_seed(master: int, *names: str) -> int:
    """Stable per-sequence seed from the master seed and a name."""
    return (master * 1_000_003 + zlib.crc32("/".join(names).encode())) % (2**31 - 1)
