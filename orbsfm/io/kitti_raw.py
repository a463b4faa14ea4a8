"""KITTI-raw reader: ``{root}/{date}/{date}_drive_{NNNN}_sync`` as downloaded.

Files are checked here first (so every problem names its file), then pykitti
turns the calibration and OXTS packets into poses exactly as the KITTI tools do.
"""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

import numpy as np

from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.readers import read_text
from orbsfm.io.sequence import SequenceSource, mask_frames, require_frames, require_min_frames

OXTS_FIELDS = 30
DRIVE_RE = re.compile(r"^(\d{4}_\d{2}_\d{2})_drive_(\d{4})(?:_sync)?$")


def parse_drive(name: str) -> tuple[str, str]:
    """``2011_09_26_drive_0001`` (or ``..._sync``) -> (``2011_09_26``, ``0001``)."""
    m = DRIVE_RE.match(name)
    if not m:
        raise InvalidValueError(f"not a KITTI-raw drive name: {name!r}")
    return m.group(1), m.group(2)


def list_drives(root: str | Path) -> list[str]:
    """Every ``{date}_drive_{NNNN}`` with a ``_sync`` folder under ``root``, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(root, "KITTI-raw root folder does not exist")
    out = []
    for date_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        for d in sorted(date_dir.glob(f"{date_dir.name}_drive_*_sync")):
            if d.is_dir():
                out.append(d.name[: -len("_sync")])
    return out


def read_calib_file(path: Path, required: dict[str, int]) -> dict[str, np.ndarray]:
    """``key: numbers`` lines; ``required`` maps each needed key to its value count."""
    if not path.is_file():
        raise InputError(path, "calibration file is missing")
    data: dict[str, np.ndarray] = {}
    for line in read_text(path, "calibration file").splitlines():
        if ":" not in line:
            continue
        key, value = line.split(":", 1)
        try:
            data[key.strip()] = np.array([float(x) for x in value.split()])
        except ValueError:
            pass  # calib_time and other non-numeric entries
    for key, count in required.items():
        if key not in data:
            raise InputError(path, f"has no {key} entry")
        if data[key].size != count:
            raise InputError(path, f"{key} has {data[key].size} values, expected {count}")
    return data


def parse_timestamps(path: Path, expected: int | None) -> np.ndarray:
    """KITTI ``YYYY-MM-DD HH:MM:SS.nnnnnnnnn`` lines -> seconds since the first.

    Whole seconds and the fraction are kept apart, so nanoseconds survive
    (an absolute POSIX time in float64 only resolves about 0.2 microseconds).
    """
    if not path.is_file():
        raise InputError(path, "timestamps file is missing")
    lines = [ln.strip() for ln in read_text(path, "timestamps file").splitlines() if ln.strip()]
    if expected is not None and len(lines) != expected:
        raise InputError(path, f"has {len(lines)} timestamps for {expected} frames")
    whole, frac = [], []
    for i, ln in enumerate(lines, 1):
        try:
            head, digits = ln.split(".")
            t = dt.datetime.strptime(head, "%Y-%m-%d %H:%M:%S")
            whole.append(int((t - dt.datetime(2000, 1, 1)).total_seconds()))
            frac.append(float("0." + digits))
        except ValueError:
            raise InputError(path, f"line {i} is not a KITTI timestamp: {ln!r}") from None
    return (np.asarray(whole) - whole[0]) + (np.asarray(frac) - frac[0])


def check_oxts(files: list[Path]) -> np.ndarray:
    """Each packet is one line of 30 numbers. Returns (N, 30) float64."""
    rows = []
    for f in files:
        parts = read_text(f, "OXTS packet").split()
        if len(parts) != OXTS_FIELDS:
            raise InputError(f, f"OXTS packet has {len(parts)} fields, expected {OXTS_FIELDS}")
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            raise InputError(f, "OXTS packet has non-numeric fields") from None
    return np.asarray(rows)


def read_drive(root: str | Path, drive: str, camera: str) -> SequenceSource:
    """One drive and camera of KITTI-raw.

    Args:
        root: folder holding ``{date}/``.
        drive: ``2011_09_26_drive_0001``.
        camera: ``02`` or ``03`` (``00``/``01`` for the gray pair).

    Returns:
        SequenceSource with K = P_rect_{camera}[:, :3], camera-to-world poses
        T_w_cam = T_w_imu @ inv(T_cam_imu) (world = first OXTS pose, ENU),
        and the OXTS speed |(vf, vl, vu)|.
    """
    import pykitti

    root = Path(root)
    date, number = parse_drive(drive)
    date_dir = root / date
    drive_dir = date_dir / f"{drive}_sync"
    if not drive_dir.is_dir():
        raise InputError(drive_dir, "drive folder does not exist")
    cam_key = f"{int(camera):02d}"
    calib = read_calib_file(date_dir / "calib_cam_to_cam.txt", {f"P_rect_{cam_key}": 12, "R_rect_00": 9, "P_rect_00": 12})
    read_calib_file(date_dir / "calib_velo_to_cam.txt", {"R": 9, "T": 3})
    read_calib_file(date_dir / "calib_imu_to_velo.txt", {"R": 9, "T": 3})
    s_rect = calib.get(f"S_rect_{cam_key}")

    image_dir = drive_dir / f"image_{cam_key}" / "data"
    if not image_dir.is_dir():
        raise InputError(image_dir, "camera image folder does not exist")
    oxts_dir = drive_dir / "oxts" / "data"
    oxts_files = sorted(oxts_dir.glob("*.txt"))
    require_min_frames(oxts_dir, len(oxts_files), "OXTS packets")
    # the synced drive has one packet per frame: the packets name the frames
    frames = require_frames(image_dir, [f"{f.stem}.png" for f in oxts_files], oxts_dir)
    extra = len(list(image_dir.glob("*.png"))) - len(frames)
    if extra:
        raise InputError(image_dir, f"has {extra} more images than {oxts_dir} has OXTS packets")
    packets = check_oxts(oxts_files)
    stamp_file = drive_dir / f"image_{cam_key}" / "timestamps.txt"
    if not stamp_file.is_file():
        stamp_file = drive_dir / "oxts" / "timestamps.txt"
    timestamps = parse_timestamps(stamp_file, len(frames))

    kitti = pykitti.raw(str(root), date, number)
    T_cam_imu = getattr(kitti.calib, f"T_cam{int(camera)}_imu")
    T_w_imu = np.stack([o.T_w_imu for o in kitti.oxts])
    poses = T_w_imu @ np.linalg.inv(T_cam_imu)

    K = np.asarray(calib[f"P_rect_{cam_key}"]).reshape(3, 4)[:, :3]
    mask_dir = drive_dir / "dynamic" / f"image_{cam_key}"  # synthetic with traffic
    dynamic = mask_frames(mask_dir, [f.name for f in frames])
    size = (int(s_rect[0]), int(s_rect[1])) if s_rect is not None and s_rect.size == 2 else (0, 0)
    return SequenceSource(
        dataset="kitti_raw",
        name=f"{drive}_{cam_key}",
        frames=frames,
        frame_ids=[f.stem for f in frames],
        timestamps=timestamps,
        K=K,
        size=size,
        poses=poses,
        speed=np.linalg.norm(packets[:, 8:11], axis=1),
        dynamic_frames=dynamic,
        sources={**({"dynamic": str(mask_dir)} if dynamic is not None else {}),
            "images": str(image_dir),
            "calib_cam_to_cam": str(date_dir / "calib_cam_to_cam.txt"),
            "calib_velo_to_cam": str(date_dir / "calib_velo_to_cam.txt"),
            "calib_imu_to_velo": str(date_dir / "calib_imu_to_velo.txt"),
            "oxts": str(oxts_dir),
            "timestamps": str(stamp_file),
        },
    )


def read_static_frames(path: str | Path) -> dict[str, set[str]]:
    """SfMLearner-style static-frame list: lines ``date drive_sync frame``.

    Returns:
        drive (``2011_09_26_drive_0009``) -> set of frame ids (``0000000386``).
    """
    path = Path(path)
    out: dict[str, set[str]] = {}
    if not path.is_file():
        raise InputError(path, "static-frame list does not exist")
    for i, line in enumerate(read_text(path, "static-frame list").splitlines(), 1):
        parts = line.split()
        if not parts or line.lstrip().startswith("#"):
            continue
        if len(parts) != 3:
            raise InputError(path, f"line {i} has {len(parts)} fields, expected 'date drive frame'")
        drive = parts[1][:-5] if parts[1].endswith("_sync") else parts[1]
        out.setdefault(drive, set()).add(f"{int(parts[2]):010d}")
    return out
