"""Camera geometry shared by every stage.

Convention: a pose ``T_wc`` is a 4x4 camera-to-world matrix (p_w = R p_c + t)
in the KITTI/OpenCV camera frame (x right, y down, z forward); relative motion
from frame t to t+1 is ``T_t1_t = inv(T_w_t1) @ T_w_t``, mapping points of
camera t into camera t+1. Pixel (u, v) has its centre at integer coordinates.
"""

from __future__ import annotations

import numpy as np

from orbsfm.errors import InvalidValueError


def scale_intrinsics(K: np.ndarray, src_size: tuple[int, int], dst_size: tuple[int, int]) -> np.ndarray:
    """Intrinsics of an image resized from ``src_size`` to ``dst_size``.

    Args:
        K: (3, 3) intrinsics of the source image.
        src_size, dst_size: (width, height) in pixels.

    Returns:
        (3, 3) float64. Per axis s = dst/src; f' = f s and, because pixel
        centres sit at integers and cv2.resize maps (u + 0.5) s - 0.5,
        c' = (c + 0.5) s - 0.5.
    """
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise InvalidValueError(f"K must have shape (3, 3), got {K.shape}")
    sx = dst_size[0] / src_size[0]
    sy = dst_size[1] / src_size[1]
    out = K.copy()
    out[0, 0] *= sx
    out[0, 1] *= sx
    out[1, 1] *= sy
    out[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
    out[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
    return out
