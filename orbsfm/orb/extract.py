"""ORB extraction: prepared store -> sparse ORB store, once per parameter set."""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.atomic import atomic_directory
from orbsfm.io.store import open_prepared
from orbsfm.orb.params import OrbParams, orb_id
from orbsfm.orb.store import OrbWriter, pack

if TYPE_CHECKING:
    from orbsfm.provenance.sidecars import Recording

log = logging.getLogger(__name__)


def make_detector(params: OrbParams):
    """cv2.ORB with every parameter set explicitly."""
    import cv2

    return cv2.ORB_create(
        nfeatures=params.nfeatures,
        scaleFactor=params.scale_factor,
        nlevels=params.nlevels,
        edgeThreshold=params.edge_threshold,
        firstLevel=params.first_level,
        WTA_K=params.wta_k,
        scoreType=cv2.ORB_HARRIS_SCORE if params.score_type == "harris" else cv2.ORB_FAST_SCORE,
        patchSize=params.patch_size,
        fastThreshold=params.fast_threshold,
    )


def to_gray(rgb: np.ndarray, mode: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, W) uint8 gray.

    ``rgb``: the luma of the true colours. ``bgr``: what the released code
    computes by handing an RGB array to ORB, which converts it as if it were BGR
    (red and blue weights swapped); use it to match the authors' checkpoints.
    """
    import cv2

    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise InvalidValueError(f"rgb must be (H, W, 3), got {rgb.shape}")
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY if mode == "rgb" else cv2.COLOR_BGR2GRAY)


def detect(detector, rgb: np.ndarray, mode: str) -> tuple[list, np.ndarray | None]:
    """Keypoints and (n, 32) descriptors of one frame, exactly as cv2 returns them."""
    return detector.detectAndCompute(to_gray(rgb, mode), None)


def extract_sequence(prepared: str | Path, out: str | Path, params: OrbParams, *,
                     block: int = 64, progress: bool = True, record: "Recording | None" = None) -> dict:
    """Write the sparse ORB store of one prepared store (with ``record``, its digest sidecar).

    Returns:
        summary: frames, mean and min keypoint count.
    """
    from tqdm import tqdm

    from orbsfm.provenance.versions import provenance

    src = open_prepared(prepared)
    w, h = src.size
    smallest = min(w, h) / params.scale_factor ** (params.nlevels - 1 + params.first_level)
    if smallest < 1:  # OpenCV would fail an assertion deep in its pyramid code
        raise InputError(Path(prepared), f"frames of {w}x{h} are too small for {params.nlevels} ORB levels "
                                         f"at scale factor {params.scale_factor}; lower nlevels")
    detector = make_detector(params)
    n, k = len(src), params.nfeatures
    bar = tqdm(total=n, desc=f"orb {src.attrs['dataset']}/{src.attrs['sequence']}", unit="frame",
               disable=not progress, mininterval=1.0)
    def store(found: list) -> None:  # the writer thread: pack a block's keypoints and write them
        for kps, des in found:
            writer.append(*pack(kps, des, k))

    # ORB runs in OpenCV with the GIL released: while this thread detects block i, one thread
    # reads block i + 1 (into the other of two buffers) and one packs and writes block i - 1
    starts = list(range(0, n, block))
    with (atomic_directory(out, record) as tmp, ThreadPoolExecutor(max_workers=1) as reader,
          ThreadPoolExecutor(max_workers=1) as storer):
        writer = OrbWriter(tmp, n, k, block=block)
        buffers: list = [None, None]
        nxt = reader.submit(src.frames, 0, block)
        pending = None
        for i, start in enumerate(starts):
            frames = buffers[i % 2] = nxt.result()
            if i + 1 < len(starts):
                nxt = reader.submit(src.frames, starts[i + 1], starts[i + 1] + block, buffers[(i + 1) % 2])
            found = []
            for rgb in frames:
                found.append(detect(detector, rgb, params.gray))
                bar.update(1)
            if pending is not None:
                pending.result()  # the writer's error, if any, surfaces here
            pending = storer.submit(store, found)
        if pending is not None:
            pending.result()
        bar.close()
        prov = src.attrs.get("provenance", {})
        writer.finish({
            "orb_id": orb_id(params),
            "params": asdict(params),
            "dataset": src.attrs["dataset"],
            "sequence": src.attrs["sequence"],
            "size": src.attrs["size"],
            "prepared_store": str(prepared),
            "prepared_created_utc": prov.get("created_utc"),
            "prepared_git_commit": prov.get("git_commit"),
            "provenance": provenance("orb", asdict(params), {"prepared": str(prepared)}),
        })
    counts = writer.count
    log.info("%s: %d frames, %.0f keypoints a frame (min %d)", out, n, counts.mean(), counts.min())
    return {"frames": n, "mean_keypoints": float(counts.mean()), "min_keypoints": int(counts.min())}
