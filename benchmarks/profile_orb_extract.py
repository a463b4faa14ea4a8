"""Where ORB extraction's time goes, per frame at 832x256 (docs/BENCHMARKS.md).

    .venv/bin/python benchmarks/profile_orb_extract.py

Reads a prepared store block, runs gray + detectAndCompute, packs the records
and writes them, each timed alone; plus np.fromfile of a frame's bytes (the
floor for reading a 640 KB frame) and the whole extract_sequence.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main() -> None:
    import cv2
    import numpy as np
    import zarr

    cv2.setNumThreads(1)
    zarr.config.set({"threading.max_workers": 1})
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.io.store import open_prepared
    from orbsfm.orb.extract import detect, extract_sequence, make_detector
    from orbsfm.orb.params import OrbParams
    from orbsfm.orb.store import OrbWriter, pack
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts

    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-prof-"))
    try:
        layouts.write_kitti_odometry(tmp / "raw", "00", layouts.make_drive(5, 64))
        prepare_sequence(read_sequence(tmp / "raw", "00", 2), tmp / "p.zarr", (832, 256), progress=False)
        src = open_prepared(tmp / "p.zarr")
        n = len(src)
        ms = lambda t0: (time.perf_counter() - t0) / n * 1e3
        t = time.perf_counter()
        frames = src.frames(0, n)
        read = ms(t)
        frames[0].tofile(tmp / "raw.bin")
        t = time.perf_counter()
        for _ in range(n):
            np.fromfile(tmp / "raw.bin", np.uint8)
        floor = ms(t)
        det = make_detector(OrbParams())
        t = time.perf_counter()
        found = [detect(det, f, "rgb") for f in frames]
        orb = ms(t)
        t = time.perf_counter()
        packed = [pack(k, d, 1000) for k, d in found]
        packing = ms(t)
        w = OrbWriter(tmp / "w.zarr", n, 1000)
        t = time.perf_counter()
        for r, c in packed:
            w.append(r, c)
        w.finish({})
        write = ms(t)
        t = time.perf_counter()
        extract_sequence(tmp / "p.zarr", tmp / "o.zarr", OrbParams(), progress=False)
        total = ms(t)
        print(f"ms a frame: read {read:.3f} (np.fromfile floor {floor:.3f}), gray+ORB {orb:.3f}, "
              f"pack {packing:.3f}, write {write:.3f}; extract_sequence {total:.3f}")
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
