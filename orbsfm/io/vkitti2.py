"""Virtual KITTI 2 reader: ``{root}/Scene{NN}/{condition}`` as downloaded."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orbsfm.errors import InputError
from orbsfm.io.sequence import SequenceSource, mask_frames, require_min_frames
from orbsfm.io.readers import read_text

FPS = 10.0  # vKITTI2 ships no timestamps; its scenes replay KITTI tracking at 10 Hz
DEPTH_SCALE = 100.0  # depth PNGs are uint16 centimetres


def _read_table(path: Path, n_fields: int, camera: int, what: str) -> dict[int, np.ndarray]:
    """Header line, then ``frame cameraID values...``; rows of one camera by frame."""
    if not path.is_file():
        raise InputError(path, f"{what} file is missing")
    out: dict[int, np.ndarray] = {}
    lines = read_text(path, f"{what} file").splitlines()
    for lineno, line in enumerate(lines[1:], 2):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != n_fields:
            raise InputError(path, f"line {lineno} has {len(parts)} fields, expected {n_fields} ({what})")
        try:
            frame, cam = int(parts[0]), int(parts[1])
            values = np.array([float(p) for p in parts[2:]])
        except ValueError:
            raise InputError(path, f"line {lineno} is not numeric ({what})") from None
        if cam == camera:
            out[frame] = values
    return out


def read_scene(root: str | Path, scene: str, condition: str, camera: int = 0) -> SequenceSource:
    """One scene under one condition (Camera_{camera}).

    Returns:
        SequenceSource with per-sequence K (vKITTI2 intrinsics are constant per
        scene), camera-to-world poses = inv(extrinsic) and depth paths.
    """
    root = Path(root)
    cond_dir = root / f"Scene{scene}" / condition
    if not cond_dir.is_dir():
        raise InputError(cond_dir, "scene/condition folder does not exist")
    image_dir = cond_dir / "frames" / "rgb" / f"Camera_{camera}"
    if not image_dir.is_dir():
        raise InputError(image_dir, "camera image folder does not exist")
    frames = sorted(image_dir.glob("rgb_*.jpg"))
    require_min_frames(image_dir, len(frames))
    ids = [int(f.stem.split("_")[1]) for f in frames]

    intr = _read_table(cond_dir / "intrinsic.txt", 6, camera, "intrinsics")
    extr = _read_table(cond_dir / "extrinsic.txt", 18, camera, "extrinsics")
    for table, path in ((intr, cond_dir / "intrinsic.txt"), (extr, cond_dir / "extrinsic.txt")):
        missing = [i for i in ids if i not in table]
        if missing:
            raise InputError(path, f"has no camera {camera} entry for frame(s) {missing[:5]}")
    fx, fy, cx, cy = intr[ids[0]]
    K = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
    world_to_cam = np.stack([extr[i].reshape(4, 4) for i in ids])
    poses = np.linalg.inv(world_to_cam)

    depth_dir = cond_dir / "frames" / "depth" / f"Camera_{camera}"
    depth_frames = [depth_dir / f"depth_{i:05d}.png" for i in ids] if depth_dir.is_dir() else None
    mask_dir = cond_dir / "frames" / "dynamic" / f"Camera_{camera}"  # synthetic with traffic
    dynamic = mask_frames(mask_dir, [f"dynamic_{i:05d}.png" for i in ids])
    return SequenceSource(
        dataset="vkitti2",
        name=f"Scene{scene}_{condition}",
        frames=frames,
        frame_ids=[f"{i:05d}" for i in ids],
        timestamps=(np.asarray(ids, dtype=np.float64) - ids[0]) / FPS,
        K=K,
        size=(0, 0),
        poses=poses,
        depth_frames=depth_frames,
        dynamic_frames=dynamic,
        sources={"images": str(image_dir), "intrinsic": str(cond_dir / "intrinsic.txt"),
                 "extrinsic": str(cond_dir / "extrinsic.txt"),
                 **({"dynamic": str(mask_dir)} if dynamic is not None else {})},
    )
