"""Snippets of consecutive frames from the stores, as tensors.

A sample is ``length`` consecutive stored frames (3 by default; the target is
the middle one in training). Each store is opened once per DataLoader worker,
on first use, and a snippet is one read call per array (RGB frames i..i+L,
ORB records i..i+L), since zarr costs about a millisecond a call.

Batch dictionary (after default collation, B samples, L frames, K keypoints):
    rgb              (B, L, 3, H, W) float32 in [0, 1]
    K                (B, 3, 3) float32 intrinsics at the stored size
    orb_xy           (B, L, K, 2) float32
    orb_response     (B, L, K) float32
    orb_descriptors  (B, L, K, 32) uint8
    orb_count        (B, L) int64
    orb              (B, L, 33, H, W) uint8 = 255 x the paper's map, only with
                     ``dense=True`` (exact, 4x lighter between processes than
                     float; ``.float() / 255`` on the device gives the map)
    poses            (B, L, 4, 4) float64 camera-to-world, only with ground truth
    index            (B,) int64 snippet index; frame_ids (B, L) int64
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from orbsfm.errors import InputError, InvalidValueError
from orbsfm.io.store import open_prepared
from orbsfm.orb.store import open_orb

# SC-SfMLearner's input normalisation of RGB in [0, 1], for every network input
RGB_MEAN, RGB_STD = 0.45, 0.225


def normalize_rgb(rgb):
    """(..., 3, H, W) RGB in [0, 1] -> what the networks see: (rgb - 0.45) / 0.225."""
    return (rgb - RGB_MEAN) / RGB_STD


try:  # a Dataset subclass when torch is there; the class works without it
    from torch.utils.data import Dataset as _Base
except ImportError:  # pragma: no cover
    _Base = object


class SnippetDataset(_Base):
    """Snippets over several sequences.

    Args:
        prepared: prepared store paths.
        orb: the matching ORB store paths (same order), or None for RGB only.
        length: frames per snippet.
        dense: also densify ORB to (L, 33, H, W) in the worker (default: leave it
            sparse and densify on the training device).
        densify_options: keyword arguments of :func:`orbsfm.orb.dense.densify`.
    """

    def __init__(self, prepared: Sequence[str | Path], orb: Sequence[str | Path] | None = None, *,
                 length: int = 3, dense: bool = False, densify_options: dict[str, Any] | None = None) -> None:
        if orb is not None and len(orb) != len(prepared):
            raise InvalidValueError(f"{len(prepared)} prepared stores but {len(orb)} ORB stores")
        if length < 2:
            raise InvalidValueError(f"a snippet needs at least 2 frames, got {length}")
        self.prepared = [Path(p) for p in prepared]
        self.orb = None if orb is None else [Path(p) for p in orb]
        self.length = length
        self.dense = dense
        self.densify_options = densify_options or {}
        # frame counts from a first, short-lived open (workers reopen lazily)
        counts = []
        for i, p in enumerate(self.prepared):
            n = len(open_prepared(p))
            if self.orb is not None:
                o = open_orb(self.orb[i])
                if len(o) != n:
                    raise InputError(self.orb[i], f"has {len(o)} frames, its prepared store {p} has {n}")
            counts.append(max(0, n - length + 1))
        self._offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._open: dict[int, tuple[Any, Any]] = {}

    def __len__(self) -> int:
        return int(self._offsets[-1])

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_open"] = {}  # store handles stay in the process that opened them
        return state

    def locate(self, index: int) -> tuple[int, int]:
        """Snippet index -> (sequence number, first frame)."""
        if not 0 <= index < len(self):
            raise IndexError(f"snippet {index} out of range 0..{len(self) - 1}")
        seq = int(np.searchsorted(self._offsets, index, side="right") - 1)
        return seq, int(index - self._offsets[seq])

    def _stores(self, seq: int):
        if seq not in self._open:
            orb = None if self.orb is None else open_orb(self.orb[seq])
            self._open[seq] = (open_prepared(self.prepared[seq]), orb)
        return self._open[seq]

    def __getitem__(self, index: int) -> dict[str, Any]:
        import torch

        seq, start = self.locate(index)
        prep, orb = self._stores(seq)
        stop = start + self.length
        rgb = torch.from_numpy(prep.frames(start, stop)).permute(0, 3, 1, 2).float().div_(255.0)
        sample: dict[str, Any] = {
            "rgb": rgb,
            "K": torch.from_numpy(prep.K.astype(np.float32)),
            "index": index,
            "frame_ids": torch.from_numpy(prep.frame_ids[start:stop]),
        }
        if prep.poses is not None:
            sample["poses"] = torch.from_numpy(prep.poses[start:stop])
        if orb is not None:
            f = orb.frames(start, stop)
            sample.update(orb_xy=torch.from_numpy(f.xy), orb_response=torch.from_numpy(f.response),
                          orb_descriptors=torch.from_numpy(f.descriptors),
                          orb_count=torch.from_numpy(f.count.astype(np.int64)))
            if self.dense:
                from orbsfm.orb.dense import densify

                h, w = rgb.shape[-2:]
                sample["orb"] = densify(sample["orb_xy"], sample["orb_descriptors"], sample["orb_response"],
                                        sample["orb_count"], h, w, dtype=torch.uint8, **self.densify_options)
        return sample
