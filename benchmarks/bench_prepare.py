"""Render and preparation throughput per core, against a bare cv2 loop.

    .venv/bin/python benchmarks/bench_prepare.py [--frames 40] [--repeats 3]

Renders one synthetic odometry sequence at 1242x375 (timing the renderer alone,
then with the PNG and depth writes of the odometry layout),
then prepares it to 832x256 with `orbsfm.prepare` and, in the same process and
on the same files, runs the bare loop a hand-written script would: cv2.imread,
BGR->RGB, cv2.resize(INTER_AREA). One thread everywhere; medians of repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import tempfile
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--size", default="832x256")
    ap.add_argument("--compression", default="none", choices=["none", "lz4", "zstd"])
    args = ap.parse_args()

    import cv2
    import zarr

    cv2.setNumThreads(1)
    zarr.config.set({"threading.max_workers": 1})

    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts

    size = tuple(int(v) for v in args.size.split("x"))
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-bench-"))
    try:
        from orbsfm.synth import rig
        from orbsfm.synth.render import render, shade

        drive = layouts.make_drive(5, args.frames)
        poses = layouts.camera_poses_odometry(drive)
        K = rig.intrinsics()
        t = time.perf_counter()
        for T in poses:
            shade(render(drive.world, K, T, *rig.NATIVE_SIZE))
        t_render_only = time.perf_counter() - t
        t = time.perf_counter()
        layouts.write_kitti_odometry(tmp, "00", drive)
        t_render = time.perf_counter() - t
        src = read_sequence(tmp, "00", 2)

        def bare() -> None:
            for f in src.frames:
                img = cv2.cvtColor(cv2.imread(str(f), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
                cv2.resize(img, size, interpolation=cv2.INTER_AREA)

        def ours() -> None:  # a fresh path each time, as under Snakemake (which clears outputs first)
            out = tmp / "00.zarr"
            if out.exists():
                shutil.rmtree(out)
            t0 = time.perf_counter()
            prepare_sequence(src, out, size, compression=args.compression, progress=False)
            return time.perf_counter() - t0

        times = {"bare": [], "prepare": []}
        for _ in range(args.repeats):
            t = time.perf_counter()
            bare()
            times["bare"].append(time.perf_counter() - t)
            times["prepare"].append(ours())
        med = {k: statistics.median(v) for k, v in times.items()}
        print({k: [round(x, 3) for x in v] for k, v in times.items()}, file=sys.stderr)
        n = args.frames
        print(json.dumps({
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
            "frames": n, "native": "1242x375", "stored": args.size, "compression": args.compression,
            "render_frames_per_s": round(n / t_render_only, 2),
            "render_and_write_png_frames_per_s": round(n / t_render, 2),
            "bare_loop_frames_per_s": round(n / med["bare"], 1),
            "prepare_frames_per_s": round(n / med["prepare"], 1),
            "prepare_over_bare_time": round(med["prepare"] / med["bare"], 3),
            "store_bytes_per_frame": sum(p.stat().st_size for p in (tmp / "00.zarr").rglob("*") if p.is_file()) // n,
        }, indent=2))
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
