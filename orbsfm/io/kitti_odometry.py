"""KITTI odometry reader: ``{root}/sequences/{NN}`` and ``{root}/poses/{NN}.txt``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orbsfm.errors import InputError
from orbsfm.io.sequence import SequenceSource, mask_frames, read_matrix_lines, require_frames, require_min_frames
from orbsfm.io.readers import read_text


def read_projection(calib_path: Path, camera: int) -> np.ndarray:
    """P{camera} (3, 4) from ``calib.txt``: labelled ``P2: ...`` lines, or the
    unlabelled variant some copies use (rows in P0..P3 order)."""
    if not calib_path.is_file():
        raise InputError(calib_path, "calibration file is missing")
    labelled: dict[str, list[str]] = {}
    unlabelled: list[list[str]] = []
    for line in read_text(calib_path, "calibration file").splitlines():
        if not line.strip():
            continue
        if ":" in line:
            key, value = line.split(":", 1)
            labelled[key.strip()] = value.split()
        else:
            unlabelled.append(line.split())
    key = f"P{camera}"
    values = labelled.get(key) if labelled else (unlabelled[camera] if camera < len(unlabelled) else None)
    if values is None:
        raise InputError(calib_path, f"has no {key} matrix")
    if len(values) != 12:
        raise InputError(calib_path, f"{key} has {len(values)} values, expected 12")
    try:
        return np.array([float(v) for v in values]).reshape(3, 4)
    except ValueError:
        raise InputError(calib_path, f"{key} is not numeric") from None


def read_poses(path: Path) -> np.ndarray:
    """KITTI pose file (12 numbers a line, row-major 3x4) -> (N, 4, 4)."""
    rows = read_matrix_lines(path, 12, what="KITTI pose")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows.reshape(-1, 3, 4)
    return poses


def read_sequence(root: str | Path, sequence: str, camera: int = 2) -> SequenceSource:
    """One odometry sequence.

    Returns:
        SequenceSource with K = P{camera}[:, :3] and, when ``poses/NN.txt``
        exists, this camera's camera-to-world poses: the file gives camera 0's,
        and camera N sits at ``c_N = -inv(K) P_N[:, 3]`` in camera 0's frame
        (T_w_camN = T_w_cam0 @ inv(T_camN_cam0), T_camN_cam0 = [I | inv(K) P_N[:, 3]]).
    """
    root = Path(root)
    seq_dir = root / "sequences" / sequence
    if not seq_dir.is_dir():
        raise InputError(seq_dir, "sequence folder does not exist")
    image_dir = seq_dir / f"image_{camera}"
    if not image_dir.is_dir():
        raise InputError(image_dir, "camera image folder does not exist")
    P = read_projection(seq_dir / "calib.txt", camera)
    K = P[:, :3]
    times_path = seq_dir / "times.txt"
    times = read_matrix_lines(times_path, 1, what="timestamp")[:, 0]
    frames = require_frames(image_dir, [f"{i:06d}.png" for i in range(len(times))], times_path)
    extra = len(list(image_dir.glob("*.png"))) - len(frames)
    if extra:  # before the frame count: a times.txt cut short is named as the cause
        raise InputError(image_dir, f"has {extra} more images than {times_path} lists")
    require_min_frames(seq_dir, len(times))

    pose_path = root / "poses" / f"{sequence}.txt"
    poses = None
    sources = {"images": str(image_dir), "calib": str(seq_dir / "calib.txt"), "times": str(times_path)}
    if pose_path.is_file():
        poses_cam0 = read_poses(pose_path)
        if len(poses_cam0) != len(frames):
            raise InputError(pose_path, f"has {len(poses_cam0)} poses for {len(frames)} images in {image_dir}")
        T_camN_cam0 = np.eye(4)
        T_camN_cam0[:3, 3] = np.linalg.solve(K, P[:, 3])
        poses = poses_cam0 @ np.linalg.inv(T_camN_cam0)
        sources["poses"] = str(pose_path)
    dynamic = mask_frames(seq_dir / f"dynamic_{camera}", [f.name for f in frames])  # synthetic with traffic
    if dynamic is not None:
        sources["dynamic"] = str(seq_dir / f"dynamic_{camera}")
    return SequenceSource(
        dataset="kitti_odometry",
        name=sequence,
        frames=frames,
        frame_ids=[f.stem for f in frames],
        timestamps=times - times[0],
        K=K,
        size=(0, 0),
        poses=poses,
        dynamic_frames=dynamic,
        sources=sources,
    )
