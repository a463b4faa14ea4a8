"""What recording digest sidecars costs the commands that write them (docs/BENCHMARKS.md).

    .venv/bin/python benchmarks/bench_digest_cost.py [--frames 500]

Renders one synthetic KITTI-odometry sequence at 1242x375 and, alternating,
twice each: prepares it at 832x256 without and with a recording (the raw
folders hashed as inputs, the store hashed as output, the sidecar written),
then extracts ORB from the store without and with one. Prints seconds (the
faster of the two runs) and the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=500)
    args = ap.parse_args()

    import cv2

    cv2.setNumThreads(1)
    from orbsfm.provenance.sidecars import Recording
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts

    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-bench-digest-"))
    try:
        layouts.write_kitti_odometry(tmp / "raw", "00", layouts.make_drive(5, args.frames))
        source = read_sequence(tmp / "raw", "00", 2)
        raw = [p for _, p in sorted(source.sources.items()) if p]
        times: dict[str, list[float]] = {k: [] for k in ("prepare", "prepare_digest", "orb", "orb_digest")}
        for _ in range(2):
            for name, record in (("prepare", None), ("prepare_digest", Recording("bench", raw))):
                out = tmp / f"{name}.zarr"
                shutil.rmtree(out, ignore_errors=True)
                t = time.perf_counter()
                prepare_sequence(source, out, (832, 256), progress=False, record=record)
                times[name].append(time.perf_counter() - t)
            for name, record in (("orb", None), ("orb_digest", Recording("bench", [tmp / "prepare.zarr"]))):
                out = tmp / f"{name}.orb.zarr"
                shutil.rmtree(out, ignore_errors=True)
                t = time.perf_counter()
                extract_sequence(tmp / "prepare.zarr", out, OrbParams(), progress=False, record=record)
                times[name].append(time.perf_counter() - t)
        best = {k: round(min(v), 2) for k, v in times.items()}
        print(json.dumps({"frames": args.frames, **{f"{k}_s": v for k, v in best.items()},
                          "prepare_ratio": round(best["prepare_digest"] / best["prepare"], 3),
                          "orb_ratio": round(best["orb_digest"] / best["orb"], 3)}))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
