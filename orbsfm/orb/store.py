"""Sparse ORB stores: ``orb/{orb_id}/{dataset}/{sequence}.zarr``.

Layout:
    records  uint8 (N, K, 49)  per frame, up to K = nfeatures keypoints in the
                               order cv2 returned them, each packed as RECORD
                               (x, y, response, angle as float32, octave as
                               int8, 32 descriptor bytes); slots past count are 0
    count    int32 (N,)        keypoints in each frame
    attrs    orb_id, params, prepared store, size, provenance, complete

Packing every field into one array makes a 3-frame snippet one read call
(zarr costs about a millisecond a call); chunks of 8 frames keep per-chunk
overhead off the write path, and lz4 makes the zero padding nearly free.
"""

from __future__ import annotations

from dataclasses import dataclass
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np

from orbsfm.errors import IncompleteWriteError, InputError, InvalidValueError, describe

RECORD = np.dtype([("x", "<f4"), ("y", "<f4"), ("response", "<f4"), ("angle", "<f4"),
                   ("octave", "i1"), ("descriptor", "u1", (32,))])
RECORD_BYTES = RECORD.itemsize  # 49
CHUNK_FRAMES = 8


@dataclass
class OrbFrames:
    """Sparse ORB of n frames, padded to K keypoints.

    Attributes:
        xy: (n, K, 2) float32 pixel coordinates (cv2 KeyPoint.pt).
        response: (n, K) float32.
        angle: (n, K) float32 degrees.
        octave: (n, K) int8 pyramid level.
        descriptors: (n, K, 32) uint8.
        count: (n,) int32 valid keypoints per frame.
    """

    xy: np.ndarray
    response: np.ndarray
    angle: np.ndarray
    octave: np.ndarray
    descriptors: np.ndarray
    count: np.ndarray


def pack(keypoints: list, descriptors: np.ndarray | None, k: int) -> tuple[np.ndarray, int]:
    """cv2 keypoints + descriptors -> ((K, 49) uint8 records, count)."""
    n = len(keypoints)
    if n > k:
        raise InvalidValueError(f"{n} keypoints do not fit in {k} slots")
    import cv2

    rec = np.zeros(k, dtype=RECORD)
    if n:
        xy = cv2.KeyPoint_convert(keypoints)  # (n, 2) float32, in C++
        rec["x"][:n], rec["y"][:n] = xy[:, 0], xy[:, 1]
        for field_, dtype in (("response", np.float32), ("angle", np.float32), ("octave", np.int8)):
            rec[field_][:n] = np.fromiter(map(attrgetter(field_), keypoints), dtype, n)  # 2.7x a list of tuples
        rec["descriptor"][:n] = descriptors
    return rec.view(np.uint8).reshape(k, RECORD_BYTES), n


def unpack(records: np.ndarray, count: np.ndarray) -> OrbFrames:
    """(n, K, 49) uint8 records -> OrbFrames."""
    n, k, _ = records.shape
    rec = np.ascontiguousarray(records).view(RECORD).reshape(n, k)
    return OrbFrames(
        xy=np.stack([rec["x"], rec["y"]], axis=-1),
        response=rec["response"].copy(),
        angle=rec["angle"].copy(),
        octave=rec["octave"].copy(),
        descriptors=rec["descriptor"].copy(),
        count=np.asarray(count, dtype=np.int32),
    )


class OrbWriter:
    """Fill an ORB store frame by frame (inside ``atomic_directory``)."""

    def __init__(self, path: Path, n: int, k: int, block: int = 64, direct: bool = True) -> None:
        import zarr
        from zarr.codecs import BloscCodec

        self.path = Path(path)
        self.group = zarr.open_group(str(path), mode="w")
        # 8 frames a chunk, lz4: measured best of 1/4/8/16/32 x zstd/lz4/none for
        # writing (0.26 ms a frame) and random 3-frame reads (1.4 ms), 32 KB a frame
        self.records = self.group.create_array("records", shape=(n, k, RECORD_BYTES), dtype="uint8",
                                               chunks=(CHUNK_FRAMES, k, RECORD_BYTES),
                                               compressors=BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"),
                                               config={"write_empty_chunks": True})
        self.count = np.zeros(n, dtype=np.int32)
        if block % CHUNK_FRAMES:
            raise InvalidValueError(f"block must be a multiple of {CHUNK_FRAMES} frames, got {block}")
        self.k, self.n, self.block = k, n, block
        self._buf: list[np.ndarray] = []
        self._next = 0
        self._chunk_file = self._direct_chunks() if direct else None

    def _direct_chunks(self):
        """chunk index -> file, when the records' chunks may be written as files (a local store,
        bytes then blosc as created above); else None. zarr-python spends about 1 ms a chunk in
        Python, five times the lz4 encoding itself; numcodecs' Blosc with the array's own codec
        settings writes the bytes zarr writes (tested)."""
        import numcodecs
        from zarr.codecs import BloscCodec

        from orbsfm.io.store import local_chunk_files

        files = local_chunk_files(self.records, 2)
        blosc = self.records.metadata.codecs[-1]
        if files is None or not isinstance(blosc, BloscCodec):
            return None
        conf = blosc.to_dict()["configuration"]
        shuffle = {"noshuffle": numcodecs.Blosc.NOSHUFFLE, "shuffle": numcodecs.Blosc.SHUFFLE,
                   "bitshuffle": numcodecs.Blosc.BITSHUFFLE}[conf["shuffle"]]
        self._blosc = numcodecs.Blosc(cname=conf["cname"], clevel=conf["clevel"], shuffle=shuffle,
                                      blocksize=conf["blocksize"])
        return lambda i: files((i, 0, 0))

    def append(self, records: np.ndarray, count: int) -> None:
        self.count[self._next + len(self._buf)] = count
        self._buf.append(records)
        if len(self._buf) == self.block:
            self._flush()

    def _flush(self) -> None:
        if not self._buf:
            return
        block = np.stack(self._buf)
        if self._chunk_file is None:
            self.records[self._next : self._next + len(self._buf)] = block
        else:  # every flush but the last starts and ends on chunk boundaries
            for j in range(0, len(block), CHUNK_FRAMES):
                chunk = block[j : j + CHUNK_FRAMES]
                if len(chunk) < CHUNK_FRAMES:  # the last chunk is stored whole, padded with zeros
                    chunk = np.concatenate([chunk, np.zeros((CHUNK_FRAMES - len(chunk), *chunk.shape[1:]), np.uint8)])
                path = self._chunk_file((self._next + j) // CHUNK_FRAMES)
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(self._blosc.encode(np.ascontiguousarray(chunk)))
        self._next += len(self._buf)
        self._buf = []

    def finish(self, attrs: dict[str, Any]) -> None:
        self._flush()
        if self._next != self.n:
            raise IncompleteWriteError(f"{self.path}: wrote {self._next} of {self.n} frames")
        self.group.create_array("count", data=self.count)
        self.group.attrs.update(attrs)
        self.group.attrs["complete"] = True


@dataclass
class OrbSequence:
    """An opened ORB store; ``frames(i, j)`` reads frames i..j-1 in one call."""

    path: Path
    records: Any
    count: np.ndarray
    attrs: dict[str, Any]

    def __len__(self) -> int:
        return int(self.records.shape[0])

    @property
    def max_keypoints(self) -> int:
        return int(self.records.shape[1])

    def frames(self, start: int, stop: int) -> OrbFrames:
        """Frames ``start`` .. ``stop - 1``; a chunk that cannot be decoded (truncated, or bytes
        lz4 rejects) raises :class:`InputError` naming the store and the frames."""
        try:
            records = self.records[start:stop]
        except Exception as e:  # zarr and blosc raise several types for a damaged chunk
            raise InputError(self.path, f"frames {start}-{stop - 1} cannot be read: a damaged chunk "
                                        f"({describe(e)})") from None
        return unpack(records, self.count[start:stop])


def open_orb(path: str | Path) -> OrbSequence:
    """Open an ORB store; refuse one that is missing, unreadable or was never completed."""
    from orbsfm.io.store import open_complete_group

    path = Path(path)
    g, attrs = open_complete_group(path, "ORB store")
    try:
        return OrbSequence(path=path, records=g["records"], count=g["count"][:], attrs=attrs)
    except Exception as e:  # a store with the wrong arrays
        raise InputError(path, f"not an ORB store ({describe(e)})") from None
