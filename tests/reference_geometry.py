"""Numpy reference geometry: exact warps the tests check the torch models and the renderer against.

Kept with the tests, not the package: no stage warps in numpy. Conventions as
:mod:`orbsfm.core.geometry` (camera-to-world poses, KITTI/OpenCV camera frame).
"""

from __future__ import annotations

import numpy as np

from orbsfm.errors import InvalidValueError


def relative_pose(T_w_a: np.ndarray, T_w_b: np.ndarray) -> np.ndarray:
    """(4, 4) transform mapping points of camera a into camera b."""
    return np.linalg.inv(T_w_b) @ T_w_a


def _reproject(depth_a: np.ndarray, T_b_a: np.ndarray, K_a: np.ndarray, K_b: np.ndarray):
    """Pixels of a moved into b: (map_x, map_y) float32 (-1 where invalid), valid, z in b."""
    h, w = depth_a.shape
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays = np.linalg.inv(K_a) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
    d = depth_a.astype(np.float64).ravel()
    finite = np.isfinite(d) & (d > 0)
    pts_b = T_b_a[:3, :3] @ (rays * np.where(finite, d, 1.0)) + T_b_a[:3, 3:4]
    z = pts_b[2]
    proj = K_b @ pts_b
    with np.errstate(divide="ignore", invalid="ignore"):
        ub, vb = proj[0] / z, proj[1] / z
    valid = finite & (z > 1e-6) & (ub >= 0) & (ub <= w - 1) & (vb >= 0) & (vb <= h - 1)
    map_x = np.where(valid, ub, -1).reshape(h, w).astype(np.float32)
    map_y = np.where(valid, vb, -1).reshape(h, w).astype(np.float32)
    return map_x, map_y, valid.reshape(h, w), np.where(valid, z, np.nan).reshape(h, w)


def inverse_warp(
    image_b: np.ndarray,
    depth_a: np.ndarray,
    T_b_a: np.ndarray,
    K_a: np.ndarray,
    K_b: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Synthesize view a by sampling image b (bilinear) at the reprojection of a's pixels.

    Args:
        image_b: (H, W, C) float image of camera b.
        depth_a: (H, W) z-depth of camera a (inf or <= 0 where invalid).
        T_b_a: (4, 4) maps camera-a points into camera b.
        K_a, K_b: (3, 3) intrinsics (K_b defaults to K_a).

    Returns:
        warped (H, W, C), valid (H, W) bool (depth valid, in front of b and
        inside b's image), projected z-depth in b (H, W).
    """
    warped, valid, z, _ = _warp(image_b, depth_a, T_b_a, K_a, K_a if K_b is None else K_b)
    return warped, valid, z


def _warp(image_b, depth_a, T_b_a, K_a, K_b):
    import cv2

    h, w = depth_a.shape
    if image_b.shape[:2] != (h, w):
        raise InvalidValueError(f"image_b must be (H, W, C) with H, W = {h, w}; got {image_b.shape}")
    map_x, map_y, valid, z = _reproject(depth_a, T_b_a, K_a, K_b)
    warped = cv2.remap(image_b.astype(np.float32), map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if warped.ndim == 2:
        warped = warped[..., None]
    return warped, valid, z, (map_x, map_y)


def photometric_check(
    image_a: np.ndarray,
    depth_a: np.ndarray,
    image_b: np.ndarray,
    depth_b: np.ndarray,
    T_b_a: np.ndarray,
    K_a: np.ndarray,
    K_b: np.ndarray | None = None,
    occlusion_tol: float = 0.02,
) -> tuple[float, float]:
    """Mean absolute error of warping b into a over valid, unoccluded pixels.

    Images are (H, W, 3) uint8 or float in 0..1; a pixel is occluded when the
    depth it lands on in b differs from its projected depth by more than
    ``occlusion_tol`` (relative). Sky (non-finite depth in a) is left out.

    Returns:
        (mean absolute error on a 0..1 scale, fraction of pixels used).
    """
    import cv2

    def unit(img: np.ndarray) -> np.ndarray:
        img = np.asarray(img)
        return img.astype(np.float32) / 255.0 if img.dtype == np.uint8 else img.astype(np.float32)

    warped, valid, z_b, (mx, my) = _warp(unit(image_b), depth_a, T_b_a, K_a, K_a if K_b is None else K_b)
    # depth b seen where a's pixels land: nearest sample avoids blending across edges
    db = np.where(np.isfinite(depth_b), depth_b, 1e9).astype(np.float32)
    d_land = cv2.remap(db, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    with np.errstate(invalid="ignore"):
        unoccluded = np.abs(d_land - z_b) <= occlusion_tol * z_b
    mask = valid & unoccluded
    if not mask.any():
        return float("nan"), 0.0
    err = np.abs(warped - unit(image_a))[mask].mean()
    return float(err), float(mask.mean())
