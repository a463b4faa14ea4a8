"""What a reader returns: one sequence of a native tree, before preparation."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.readers import read_text

MIN_FRAMES = 3  # a training snippet is 3 frames


@dataclass
class SequenceSource:
    """Frames and calibration of one native sequence (a drive+camera, an
    odometry sequence, a vKITTI2 scene+condition).

    Attributes:
        dataset: ``kitti_raw``, ``kitti_odometry`` or ``vkitti2``.
        name: the sequence's store name (``2011_09_26_drive_0001_02``, ``00``, ``Scene01_clone``).
        frames: N image paths in temporal order.
        frame_ids: N original frame ids (file stems).
        timestamps: (N,) seconds from the first frame.
        K: (3, 3) intrinsics at the native size.
        size: native (width, height).
        poses: (N, 4, 4) camera-to-world of this camera, or None.
        speed: (N,) m/s from the vehicle's own sensor (KITTI-raw OXTS), or None.
        depth_frames: N depth paths when the dataset ships depth, else None.
        dynamic_frames: N dynamic-mask paths (uint8 PNG, > 127 on moving objects) when
            the tree has them (the synthetic world with traffic), else None.
        sources: named input files, recorded in the store's provenance.
    """

    dataset: str
    name: str
    frames: list[Path]
    frame_ids: list[str]
    timestamps: np.ndarray
    K: np.ndarray
    size: tuple[int, int]
    poses: np.ndarray | None = None
    speed: np.ndarray | None = None
    depth_frames: list[Path] | None = None
    dynamic_frames: list[Path] | None = None
    sources: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.frames)
        for label, arr in (("frame_ids", self.frame_ids), ("timestamps", self.timestamps),
                           ("poses", self.poses), ("speed", self.speed), ("depth_frames", self.depth_frames),
                           ("dynamic_frames", self.dynamic_frames)):
            if arr is not None and len(arr) != n:
                raise InvalidValueError(f"{self.name}: {label} has {len(arr)} entries for {n} frames")


def require_min_frames(folder: Path, n: int, what: str = "frames") -> None:
    if n < MIN_FRAMES:
        raise InputError(folder, f"has {n} {what}; a sequence needs at least {MIN_FRAMES}")


def read_matrix_lines(path: Path, n_values: int, *, what: str) -> np.ndarray:
    """Whitespace-separated numeric rows, each with ``n_values`` numbers."""
    rows = []
    if not path.exists():
        raise InputError(path, f"{what} file is missing")
    text = read_text(path, f"{what} file")
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        parts = line.split()
        if len(parts) != n_values:
            raise InputError(path, f"line {lineno} has {len(parts)} values, expected {n_values} ({what})")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise InputError(path, f"line {lineno} is not numeric ({what})") from None
    return np.asarray(rows, dtype=np.float64).reshape(-1, n_values)


def require_frames(folder: Path, names: list[str], listed_in: Path) -> list[Path]:
    """The frame files ``names`` in ``folder``; the first missing one is an error."""
    paths = [folder / n for n in names]
    for p in paths:
        if not p.is_file():
            raise InputError(p, f"image is missing ({listed_in.name} lists {len(names)} frames)")
    return paths


def mask_frames(folder: Path, names: list[str]) -> list[Path] | None:
    """The dynamic masks ``names`` in ``folder`` if the folder exists (the first missing one is an
    error), else None: a tree without masks has no moving objects marked."""
    if not folder.is_dir():
        return None
    paths = [folder / n for n in names]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        raise InputError(missing[0], f"dynamic mask missing ({len(missing)} of {len(paths)} in {folder})")
    return paths

