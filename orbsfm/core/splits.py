"""Frame selection and train/val splits (pure functions)."""

from __future__ import annotations

import random
from typing import Iterable, Sequence

import numpy as np

from orbsfm.errors import InvalidValueError


def moving_frames(speed: np.ndarray, timestamps: np.ndarray, min_speed: float) -> np.ndarray:
    """Indices of frames kept by the OXTS speed rule.

    The first frame is kept; a later frame is kept once the distance travelled
    since the last kept frame (trapezoid rule on speed over the timestamps)
    reaches ``min_speed`` times the median frame interval. Above ``min_speed``
    every frame is kept, slower motion is thinned, a stopped car adds none.
    (SfMLearner's loader meant this but divides by dt instead of multiplying.)

    Args:
        speed: (N,) m/s.
        timestamps: (N,) seconds, increasing.

    Returns:
        (M,) int64 indices, increasing.
    """
    speed = np.asarray(speed, dtype=np.float64)
    t = np.asarray(timestamps, dtype=np.float64)
    if speed.shape != t.shape or speed.ndim != 1:
        raise InvalidValueError(f"speed and timestamps must both be (N,), got {speed.shape} and {t.shape}")
    if len(t) < 2:
        return np.arange(len(t))
    dt = np.diff(t)
    step = 0.5 * (speed[1:] + speed[:-1]) * dt
    threshold = min_speed * float(np.median(dt)) * (1 - 1e-9)
    keep = [0]
    travelled = 0.0
    for i, s in enumerate(step, 1):
        travelled += s
        if travelled >= threshold and travelled > 0:
            keep.append(i)
            travelled = 0.0
    return np.asarray(keep, dtype=np.int64)


def split_by_drive(drives: Sequence[str], val_fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """Split drives (not frames: both cameras of a drive land on one side).

    ``round(val_fraction * n)`` drives, at least one when there are two or
    more drives and ``val_fraction > 0``, go to validation; the choice is a
    seeded shuffle of the sorted names, so it does not depend on input order.

    Returns:
        (train drives, val drives), each sorted.
    """
    names = sorted(set(drives))
    n_val = int(round(val_fraction * len(names)))
    if val_fraction > 0 and len(names) >= 2:
        n_val = max(n_val, 1)
    shuffled = names[:]
    random.Random(seed).shuffle(shuffled)
    val = sorted(shuffled[:n_val])
    train = sorted(set(names) - set(val))
    return train, val


def training_drives(all_drives: Iterable[str], test_scenes: Iterable[str]) -> list[str]:
    """Drives left for training once the test scenes are removed."""
    test = set(test_scenes)
    return sorted(d for d in set(all_drives) if d not in test)
