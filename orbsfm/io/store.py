"""Prepared per-sequence zarr stores: written atomically, opened once.

Layout of ``prepared/{dataset}/{sequence}.zarr``:
    rgb         uint8   (N, H, W, 3)  one chunk per frame
    K           float64 (3, 3)        intrinsics at the stored size
    poses       float64 (N, 4, 4)     camera-to-world, only when ground truth exists
    frame_ids   int64   (N,)          original frame numbers (file stems)
    timestamps  float64 (N,)          seconds from the sequence's first frame
    attrs       dataset, sequence, size, original_size, provenance, complete
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from orbsfm.errors import IncompleteWriteError, InputError, InvalidValueError, describe

FORMAT_VERSION = 1
# Frame chunk codecs. Uncompressed is the default: it writes 3-4x faster than
# zstd and reads fastest for training, and real KITTI frames shrink little.
COMPRESSION = ("none", "lz4", "zstd")


def _compressors(name: str):
    from zarr.codecs import BloscCodec, ZstdCodec

    if name == "none":
        return None
    if name == "lz4":
        return BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle")
    if name == "zstd":
        return ZstdCodec(level=3)
    raise InvalidValueError(f"compression must be one of {COMPRESSION}, got {name!r}")


class PreparedWriter:
    """Fill one prepared store block by block (inside :func:`orbsfm.io.atomic.atomic_directory`)."""

    def __init__(self, path: Path, n: int, size: tuple[int, int], block: int = 16, compression: str = "none") -> None:
        import zarr

        self.path = Path(path)
        self.group = zarr.open_group(str(path), mode="w")
        w, h = size
        # write_empty_chunks: zarr otherwise scans every chunk for "all fill value"
        # before writing it, which costs 3x the write itself
        self.rgb = self.group.create_array("rgb", shape=(n, h, w, 3), dtype="uint8", chunks=(1, h, w, 3),
                                           compressors=_compressors(compression),
                                           config={"write_empty_chunks": True})
        self.n = n
        self.block = block
        self._buf: list[np.ndarray] = []
        self._next = 0

    def append(self, frame: np.ndarray) -> None:
        """frame: (H, W, 3) uint8 RGB."""
        self._buf.append(frame)
        if len(self._buf) == self.block:
            self._flush()

    def _flush(self) -> None:
        if self._buf:
            k = len(self._buf)
            self.rgb[self._next : self._next + k] = np.stack(self._buf)
            self._next += k
            self._buf = []

    def finish(self, *, K: np.ndarray, frame_ids: np.ndarray, timestamps: np.ndarray,
               poses: np.ndarray | None, attrs: dict[str, Any], dynamic: np.ndarray | None = None,
               dynamic_fraction: np.ndarray | None = None) -> None:
        """``dynamic``: (N, H, W) uint8 0/1 mask of moving objects at the stored size, and
        ``dynamic_fraction``: (N,) the share of native pixels they cover (synthetic traffic)."""
        self._flush()
        if self._next != self.n:
            raise IncompleteWriteError(f"{self.path}: wrote {self._next} of {self.n} frames")
        g = self.group
        g.create_array("K", data=np.asarray(K, dtype=np.float64))
        g.create_array("frame_ids", data=np.asarray(frame_ids, dtype=np.int64))
        g.create_array("timestamps", data=np.asarray(timestamps, dtype=np.float64))
        if poses is not None:
            g.create_array("poses", data=np.asarray(poses, dtype=np.float64), chunks=(len(poses), 4, 4))
        if dynamic is not None:
            h, w = dynamic.shape[1:]
            g.create_array("dynamic", data=np.asarray(dynamic, dtype=np.uint8), chunks=(1, h, w))
            g.create_array("dynamic_fraction", data=np.asarray(dynamic_fraction, dtype=np.float64))
        g.attrs.update({**attrs, "format_version": FORMAT_VERSION})
        g.attrs["complete"] = True  # written last: a store without it is never read


@dataclass
class PreparedSequence:
    """An opened prepared store. ``rgb`` is the lazy zarr array (N, H, W, 3)."""

    path: Path
    rgb: Any
    K: np.ndarray
    frame_ids: np.ndarray
    timestamps: np.ndarray
    poses: np.ndarray | None
    attrs: dict[str, Any]
    dynamic: Any = None  # (N, H, W) uint8 lazy zarr array, 1 on moving objects; None: none marked
    dynamic_fraction: np.ndarray | None = None  # (N,) share of each native frame moving objects cover
    _files: Any = field(default=False, init=False, repr=False, compare=False)  # False: not looked at yet

    def __len__(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the stored frames."""
        return int(self.rgb.shape[2]), int(self.rgb.shape[1])

    def frames(self, start: int, stop: int, out: np.ndarray | None = None) -> np.ndarray:
        """Frames ``start`` .. ``stop - 1``: (n, H, W, 3) uint8, the bytes ``rgb[start:stop]`` gives.

        ``out``: a (m >= n, H, W, 3) uint8 buffer to read into (its first n frames are
        returned); a reader of many blocks saves the page faults of fresh memory, as
        much time as the read itself.

        An uncompressed store on a local disk (the default) is read straight from its
        chunk files, one frame a file as the Zarr v3 layout names them: zarr-python
        spends about 0.4 ms a chunk in Python, ten times the read itself (BENCHMARKS,
        ORB extraction). Any other store is read through zarr.
        """
        n = len(self)
        start, stop = max(0, start), min(stop, n)
        files = self._chunk_files()
        if files is None or stop <= start:
            return self._read(start, stop)
        _, h, w, c = self.rgb.shape
        if out is None or out.shape[0] < stop - start or out.shape[1:] != (h, w, c) or out.dtype != np.uint8:
            out = np.empty((stop - start, h, w, c), dtype=np.uint8)
        out = out[: stop - start]
        try:
            for i in range(start, stop):
                with open(files((i, 0, 0, 0)), "rb") as f:
                    if f.readinto(memoryview(out[i - start]).cast("B")) != h * w * c:
                        raise OSError("short chunk")
        except OSError:  # a chunk zarr would fill or read otherwise: let zarr decide
            return self._read(start, stop)
        return out

    def _read(self, start: int, stop: int) -> np.ndarray:
        """``rgb[start:stop]`` through zarr; a chunk it cannot decode (truncated, corrupt)
        raises :class:`InputError` naming the store and the frames."""
        try:
            return self.rgb[start:stop]
        except Exception as e:  # zarr and its codecs raise several types for a damaged chunk
            raise InputError(self.path, f"frames {start}-{stop - 1} cannot be read: a damaged chunk "
                                        f"({describe(e)})") from None

    def _chunk_files(self):
        """A function frame -> chunk file path, when the frames may be read as raw files; else None."""
        if self._files is False:
            _, h, w, c = self.rgb.shape
            whole_frames = self.rgb.dtype == np.uint8 and tuple(self.rgb.chunks) == (1, h, w, c)
            self._files = local_chunk_files(self.rgb, 1) if whole_frames else None
        return self._files


def local_chunk_files(array: Any, codecs: int):
    """chunk index tuple -> file, for a zarr v3 array on a local disk whose codec chain has
    ``codecs`` codecs, the bytes codec first (1: raw bytes; 2: bytes then one compressor);
    None for any other array. Shared by the readers and writers that handle chunk files
    themselves, where zarr-python's per-chunk overhead outweighs the work."""
    try:
        from zarr.codecs import BytesCodec
        from zarr.storage import LocalStore

        meta, store = array.metadata, array.store
        if not (isinstance(store, LocalStore) and len(meta.codecs) == codecs
                and isinstance(meta.codecs[0], BytesCodec)):
            return None
        root = Path(str(store.root)) / array.path
        key = meta.chunk_key_encoding.encode_chunk_key
    except (ImportError, AttributeError):  # another zarr layout: let zarr do it
        return None
    return lambda index: root / key(tuple(index))


def open_complete_group(path: Path, what: str):
    """(zarr group, attrs) of a finished store; a missing, unreadable or unfinished one raises
    :class:`InputError` naming ``path`` (``what``: "prepared store", "ORB store")."""
    import zarr

    from orbsfm.io.checked_blosc import install

    install()  # a truncated lz4 chunk is an error, not a read past its end

    if not path.is_dir():
        raise InputError(path, f"{what} does not exist")
    try:
        g = zarr.open_group(str(path), mode="r")
        attrs = dict(g.attrs)
    except Exception as e:  # zarr raises several types for a broken store
        raise InputError(path, f"not a readable zarr store ({describe(e)})") from None
    if not attrs.get("complete"):
        raise InputError(path, f"{what} is incomplete (its writer did not finish)")
    return g, attrs


def open_prepared(path: str | Path) -> PreparedSequence:
    """Open a prepared store; refuse one that is missing or was never completed."""
    path = Path(path)
    g, attrs = open_complete_group(path, "prepared store")
    return PreparedSequence(
        path=path,
        rgb=g["rgb"],
        K=g["K"][:],
        frame_ids=g["frame_ids"][:],
        timestamps=g["timestamps"][:],
        poses=g["poses"][:] if "poses" in g else None,
        attrs=attrs,
        dynamic=g["dynamic"] if "dynamic" in g else None,
        dynamic_fraction=g["dynamic_fraction"][:] if "dynamic_fraction" in g else None,
    )
