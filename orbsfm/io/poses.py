"""KITTI pose files: 12 numbers a line (row-major 3x4 camera-to-world), or 13
with the frame index first (the variant kitti-odom-eval reads).

Every problem is reported as ``InputError`` naming the file and the 1-based line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.atomic import RenameHook, write_text

#: max |R^T R - I| accepted as a rotation; files printed with 6 decimals stay well inside.
RIGID_TOLERANCE = 1e-3


@dataclass(frozen=True)
class PoseFile:
    """Poses read from one file.

    Attributes:
        frames: (N,) frame indices (0..N-1 for a 12-column file), strictly increasing.
        poses: (N, 4, 4) float64 camera-to-world.
        path: where they came from.
        columns: 12 or 13.
    """

    frames: np.ndarray
    poses: np.ndarray
    path: Path
    columns: int = 12

    def __len__(self) -> int:
        return len(self.frames)


def read_pose_file(path: str | Path) -> PoseFile:
    """Read and check a KITTI pose file (12 or 13 columns, finite, rigid rotations)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(path, "pose file not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(path, f"cannot read pose file ({e})") from None
    rows: list[list[float]] = []
    lines: list[int] = []
    width = None
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        fields = line.split()
        if len(fields) not in (12, 13):
            raise InputError(path, f"line {n}: {len(fields)} columns, expected 12 (3x4 pose) or 13 (frame index + pose)")
        if width is not None and len(fields) != width:
            raise InputError(path, f"line {n}: {len(fields)} columns where earlier lines have {width}")
        width = len(fields)
        try:
            values = [float(v) for v in fields]
        except ValueError as e:
            raise InputError(path, f"line {n}: not a number ({e})") from None
        rows.append(values)
        lines.append(n)
    if not rows:
        raise InputError(path, "no poses in file")
    a = np.asarray(rows, dtype=np.float64)
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InputError(path, f"line {lines[int(np.argmax(bad))]}: NaN or infinite value")
    if width == 13:
        idx = a[:, 0]
        if (idx != np.round(idx)).any() or (idx < 0).any():
            i = int(np.argmax((idx != np.round(idx)) | (idx < 0)))
            raise InputError(path, f"line {lines[i]}: frame index {idx[i]} is not a non-negative integer")
        frames = idx.astype(np.int64)
        dec = np.flatnonzero(np.diff(frames) <= 0)
        if len(dec):
            raise InputError(path, f"line {lines[dec[0] + 1]}: frame index {frames[dec[0] + 1]} does not increase")
        a = a[:, 1:]
    else:
        frames = np.arange(len(a), dtype=np.int64)
    poses = np.tile(np.eye(4), (len(a), 1, 1))
    poses[:, :3, :] = a.reshape(-1, 3, 4)
    R = poses[:, :3, :3]
    ortho = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(R)
    bad = (ortho > RIGID_TOLERANCE) | (det <= 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(path, f"line {lines[i]}: not a rotation (max |R^T R - I| = {ortho[i]:.3g}, det = {det[i]:.4g})")
    return PoseFile(frames, poses, path, width)


def write_pose_file(path: str | Path, poses: np.ndarray, frames: np.ndarray | None = None,
                    record: RenameHook | None = None) -> None:
    """Write (N, 4, 4) or (N, 3, 4) poses atomically; 13 columns when ``frames`` is given;
    with ``record``, its digest sidecar (:mod:`orbsfm.provenance.sidecars`)."""
    path = Path(path)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] not in ((4, 4), (3, 4)):
        raise InvalidValueError(f"poses must be (N, 4, 4) or (N, 3, 4), got {poses.shape}")
    flat = poses[:, :3, :].reshape(len(poses), 12)
    lines = (" ".join(f"{v:.9e}" for v in row) for row in flat)
    if frames is not None:
        lines = (f"{int(f)} {line}" for f, line in zip(frames, lines, strict=True))
    write_text(path, "".join(line + "\n" for line in lines), record)
