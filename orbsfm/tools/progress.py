"""The progress bar every long stage shows (tqdm), in one place."""

from __future__ import annotations


def progress_bar(total: int, desc: str, quiet: bool = False, unit: str = "frame"):
    """A tqdm bar over ``total`` items, refreshed at most once a second; ``quiet`` hides it."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=quiet, mininterval=1.0)
