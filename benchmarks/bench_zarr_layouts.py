"""Zarr layout choices behind the stores (figures quoted in docs/BENCHMARKS.md).

    .venv/bin/python benchmarks/bench_zarr_layouts.py

1. Frame chunks (832x256x3 uint8): write cost per frame for zstd, lz4 and no
   compression, and with zarr's default empty-chunk scan vs write_empty_chunks=True.
2. ORB records (1000 x 49 bytes a frame, 650 filled): chunks of 1/4/8/16/32
   frames x zstd/lz4/none: write ms a frame, random 3-frame read ms, KB a frame.
One zarr worker thread.
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
import zarr
from zarr.codecs import BloscCodec, ZstdCodec

zarr.config.set({"threading.max_workers": 1})
CODECS = {"zstd": ZstdCodec(level=3), "lz4": BloscCodec(cname="lz4", clevel=5, shuffle="noshuffle"), "none": None}


def size_kb(path: str, n: int) -> float:
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs) / n / 1e3


def main() -> None:
    d = tempfile.mkdtemp(prefix="orbsfm-zarr-")
    g = zarr.open_group(f"{d}/bench.zarr", mode="w")
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 255, (64, 256, 832, 3), dtype=np.uint8)
    print("frame chunks, write ms a frame:")
    for name, codec in CODECS.items():
        for empty in (False, True):
            a = g.create_array(f"rgb_{name}_{empty}", shape=frames.shape, dtype="uint8", chunks=(1, 256, 832, 3),
                               compressors=codec, config={"write_empty_chunks": empty})
            t = time.perf_counter()
            for i in range(0, 64, 16):
                a[i:i + 16] = frames[i:i + 16]
            print(f"  {name:5s} write_empty_chunks={empty!s:5s} {(time.perf_counter() - t) / 64 * 1e3:6.2f}")
    rec = np.zeros((256, 1000, 49), np.uint8)
    rec[:, :650] = rng.integers(0, 255, (256, 650, 49))
    starts = np.random.default_rng(2).integers(0, 250, 100)
    print("ORB records: chunk frames, codec, write ms a frame, random 3-frame read ms, KB a frame")
    for c in (1, 4, 8, 16, 32):
        for name, codec in CODECS.items():
            r = g.create_array(f"rec_{c}_{name}", shape=rec.shape, dtype="uint8", chunks=(c, 1000, 49),
                               compressors=codec, config={"write_empty_chunks": True})
            t = time.perf_counter()
            for i in range(0, 256, 64):
                r[i:i + 64] = rec[i:i + 64]
            w = (time.perf_counter() - t) / 256 * 1e3
            t = time.perf_counter()
            for s in starts:
                r[s:s + 3]
            rd = (time.perf_counter() - t) / 100 * 1e3
            print(f"  {c:3d} {name:5s} {w:6.3f} {rd:6.2f} {size_kb(f'{d}/bench.zarr/rec_{c}_{name}', 256):6.1f}")


if __name__ == "__main__":
    main()
