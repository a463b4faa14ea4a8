"""Native sequence -> ``prepared/{dataset}/{sequence}.zarr``.

Frames are decoded, checked (readable, complete, one size), resized with
cv2 (area interpolation by default) and written in blocks; the intrinsics are
scaled per axis. The store appears under its final name only when complete.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from orbsfm.core.geometry import scale_intrinsics
from orbsfm.errors import InputError
from orbsfm.io.atomic import atomic_directory
from orbsfm.io.images import read_rgb
from orbsfm.io.sequence import MIN_FRAMES, SequenceSource
from orbsfm.io.store import PreparedWriter

if TYPE_CHECKING:
    from orbsfm.provenance.sidecars import Recording

log = logging.getLogger(__name__)

INTERPOLATION = {"area": 3, "linear": 1, "cubic": 2}  # cv2.INTER_AREA, INTER_LINEAR, INTER_CUBIC


@dataclass
class PrepareResult:
    """What one preparation job did."""

    store: Path
    frames_total: int
    frames_kept: int
    original_size: tuple[int, int]
    size: tuple[int, int]


def _read_mask(path: Path) -> np.ndarray:
    """(H, W) bool: a dynamic-mask PNG's pixels above 127."""
    import cv2

    m = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise InputError(path, "not a readable mask image")
    return m > 127


def prepare_sequence(
    source: SequenceSource,
    out: str | Path,
    size: tuple[int, int],
    *,
    keep: np.ndarray | None = None,
    interpolation: str = "area",
    compression: str = "none",
    selection: dict[str, Any] | None = None,
    progress: bool = True,
    record: "Recording | None" = None,
) -> PrepareResult:
    """Write the prepared store of ``source``.

    Args:
        source: the native sequence (from a reader in :mod:`orbsfm.io`).
        out: store path, ``prepared/{dataset}/{sequence}.zarr``.
        size: stored (width, height).
        keep: indices of frames to keep (static frames removed); all if None.
        compression: codec of the frame chunks (``none``, ``lz4``, ``zstd``).
        selection: how ``keep`` was chosen, recorded in the store.
        record: leave the store's digest sidecar (:mod:`orbsfm.provenance.sidecars`), its
            inputs the source's files.
    """
    # One function on purpose: read, resize, write and record provenance in one atomic
    # folder; the steps share the writer and the progress bar.
    import cv2
    from tqdm import tqdm

    from orbsfm.provenance.versions import provenance

    out = Path(out)
    n_total = len(source.frames)
    keep = np.arange(n_total) if keep is None else np.asarray(keep, dtype=np.int64)
    if len(keep) < MIN_FRAMES:
        folder = Path(source.sources.get("images", source.frames[0].parent if source.frames else "."))
        raise InputError(folder, f"only {len(keep)} of {n_total} frames remain after static-frame removal; "
                                 f"a sequence needs at least {MIN_FRAMES}")
    interp = INTERPOLATION[interpolation]
    native: tuple[int, int] | None = None
    bar = tqdm(total=len(keep), desc=f"prepare {source.dataset}/{source.name}", unit="frame",
               disable=not progress, mininterval=1.0)
    with atomic_directory(out, record) as tmp:
        writer = PreparedWriter(tmp, len(keep), size, compression=compression)
        masks, fractions = [], []
        for i in keep:
            if source.dynamic_frames is not None:
                m = _read_mask(source.dynamic_frames[int(i)])
                fractions.append(float(m.mean()))
                small = cv2.resize(m.astype(np.float32), size, interpolation=cv2.INTER_AREA) if m.shape[::-1] != size else m
                masks.append(small > 0.5)
            path = source.frames[int(i)]
            rgb = read_rgb(path)
            h, w = rgb.shape[:2]
            if native is None:
                native = (w, h)
                if source.size != (0, 0) and source.size != native:
                    raise InputError(path, f"image is {w}x{h} but the calibration says {source.size[0]}x{source.size[1]}")
            elif (w, h) != native:
                raise InputError(path, f"image is {w}x{h}, the sequence's first frame is {native[0]}x{native[1]}")
            writer.append(rgb if (w, h) == size else cv2.resize(rgb, size, interpolation=interp))
            bar.update(1)
        bar.close()
        assert native is not None
        parameters = {"size": list(size), "interpolation": interpolation, "compression": compression,
                      "selection": selection or {"rule": "all"}}
        writer.finish(
            K=scale_intrinsics(source.K, native, size),
            frame_ids=np.array([int(source.frame_ids[i]) for i in keep]),
            timestamps=source.timestamps[keep],
            poses=None if source.poses is None else source.poses[keep],
            dynamic=np.stack(masks) if masks else None,
            dynamic_fraction=np.array(fractions) if masks else None,
            attrs={
                "dataset": source.dataset,
                "sequence": source.name,
                "size": list(size),
                "original_size": list(native),
                "original_K": np.asarray(source.K).tolist(),
                "frames_total": n_total,
                "frames_kept": int(len(keep)),
                "has_poses": source.poses is not None,
                "has_dynamic": bool(masks),
                "provenance": provenance("prepare", parameters, source.sources),
            },
        )
    log.info("%s: %d of %d frames at %dx%d", out, len(keep), n_total, *size)
    return PrepareResult(out, n_total, int(len(keep)), native, size)
