"""The KITTI-raw training manifest: which stores train, which validate, and
which odometry test sequences were cut from training drives."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

from orbsfm.core.splits import split_by_drive, training_drives
from orbsfm.errors import InputError
from orbsfm.io.atomic import write_text
from orbsfm.io.kitti_raw import parse_drive
from orbsfm.io.readers import read_text, read_yaml


def read_drive_list(path: str | Path) -> list[str]:
    """One drive name a line (``2011_09_26_drive_0002``); ``#`` comments allowed."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "drive list does not exist")
    out = []
    for i, line in enumerate(read_text(path, "drive list").splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            parse_drive(line)
        except ValueError:
            raise InputError(path, f"line {i} is not a drive name: {line!r}") from None
        out.append(line[:-5] if line.endswith("_sync") else line)
    return out


def read_odometry_mapping(path: str | Path) -> dict[str, dict[str, Any]]:
    path = Path(path)
    data = read_yaml(path, "odometry-to-raw mapping") or {}
    if not isinstance(data, dict):
        raise InputError(path, "odometry-to-raw mapping is not a mapping of sequence to drive")
    for seq, entry in data.items():
        if not isinstance(entry, dict) or "drive" not in entry:
            raise InputError(path, f"entry {seq!r} has no 'drive'")
    return {str(k): v for k, v in data.items()}


def build_manifest(
    drives: Iterable[str],
    cameras: Iterable[str],
    test_scenes: Iterable[str],
    val_fraction: float,
    seed: int,
    odometry_mapping: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """The split as data (pure). Store names are ``{drive}_{camera}``."""
    drives = sorted(set(drives))
    cameras = list(cameras)
    test = sorted(set(test_scenes))
    train_pool = training_drives(drives, test)
    train, val = split_by_drive(train_pool, val_fraction, seed)
    in_training = set(train) | set(val)
    return {
        "dataset": "kitti_raw",
        "cameras": cameras,
        "val_fraction": val_fraction,
        "split_seed": seed,
        "train_drives": train,
        "val_drives": val,
        "excluded_test_drives": sorted(set(drives) & set(test)),
        "train": [f"{d}_{c}" for d in train for c in cameras],
        "val": [f"{d}_{c}" for d in val for c in cameras],
        # Facts of the split rule, whatever was downloaded: odometry sequences whose
        # raw drive is not an Eigen test drive (on full KITTI: 01 02 06 08 09 10) ...
        "odometry_overlapping_training_split": sorted(
            s for s, e in odometry_mapping.items()
            if e["drive"] not in set(test) and e.get("in_raw_release", True)),
        # ... and those whose raw drive is in this run's training or validation set.
        "odometry_in_this_training_set": {
            s: e["drive"] for s, e in sorted(odometry_mapping.items()) if e["drive"] in in_training},
    }


def write_manifest(out: str | Path, manifest: dict[str, Any], stores: dict[str, dict[str, Any]]) -> None:
    """Write the manifest JSON atomically, with per-store frame counts, and its digest sidecar
    (made from the stores it lists)."""
    from orbsfm.provenance.sidecars import Recording

    out = Path(out)
    missing = [n for n in manifest["train"] + manifest["val"] if n not in stores]
    if missing:
        raise InputError(out.parent, f"manifest names stores that were not prepared: {missing[:5]}")
    manifest = {**manifest, "stores": stores,
                "frames": {"train": sum(stores[n]["frames"] for n in manifest["train"]),
                           "val": sum(stores[n]["frames"] for n in manifest["val"])}}
    write_text(out, json.dumps(manifest, indent=2) + "\n", Recording("orbsfm manifest", [s["path"] for s in stores.values()]))
