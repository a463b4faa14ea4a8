"""Image decoding with errors that name the file (cv2.imread only says None)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orbsfm.errors import InputError

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"
_JPEG_MAGIC = b"\xff\xd8"
_JPEG_END = b"\xff\xd9"


def _check_complete(path: Path, data: bytes) -> None:
    """libpng/libjpeg decode truncated files with a warning; refuse them here."""
    if data.startswith(_PNG_MAGIC):
        if not data.rstrip(b"\x00").endswith(_PNG_END):
            raise InputError(path, "truncated PNG (no IEND chunk at the end of the file)")
    elif data.startswith(_JPEG_MAGIC):
        if _JPEG_END not in data[-64:]:
            raise InputError(path, "truncated JPEG (no end-of-image marker)")


def read_rgb(path: str | Path) -> np.ndarray:
    """Decode an 8-bit image as RGB.

    Returns:
        (H, W, 3) uint8, channels R, G, B. Gray images are repeated to 3 channels.
    """
    import cv2

    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(path, "image file is missing") from None
    except OSError as e:
        raise InputError(path, f"image file cannot be read ({e.strerror})") from None
    if not data:
        raise InputError(path, "image file is empty")
    _check_complete(path, data)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError(path, "not a decodable image")
    if img.dtype != np.uint8:
        raise InputError(path, f"expected an 8-bit image, got {img.dtype}")
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_depth_png(path: str | Path, scale: float, invalid: tuple[int, ...] = (0,)) -> np.ndarray:
    """Decode a uint16 depth PNG; depth = value / scale, ``invalid`` values -> inf
    (KITTI: 0 = no measurement; vKITTI2: 65535 = sky).

    Returns:
        (H, W) float32 metres.
    """
    import cv2

    path = Path(path)
    if not path.is_file():
        raise InputError(path, "depth file is missing")
    data = path.read_bytes()
    _check_complete(path, data)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 2:
        raise InputError(path, "expected a single-channel 16-bit depth PNG")
    depth = img.astype(np.float32) / scale
    depth[np.isin(img, invalid)] = np.inf
    return depth
