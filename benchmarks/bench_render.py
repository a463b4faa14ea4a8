"""Seconds to render one 621x188 frame of the synthetic world, clean and with grades and blur.

    .venv/bin/python benchmarks/bench_render.py [--frames 10 30 50] [--repeats 3]
    # against another commit, in the same shell command (its checkout at OLD):
    PYTHONPATH=OLD .venv/bin/python benchmarks/bench_render.py; .venv/bin/python benchmarks/bench_render.py

Renders frames of validation route 7001 through ``orbsfm.synth.layouts._render``
(the render, its lighting, the blur and the camera's gain and noise: what every
layout writes per image), one thread, and prints the median over repeats of the
mean seconds a frame for each setting as one JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

SETTINGS = {
    "clean": {},
    "grade 4 %": {"grade": 0.04},
    "grade 4 % + blur 10 ms": {"grade": 0.04, "blur": 0.01},
    "every effect (config/effects.yaml)": {"exposure": 0.05, "noise": 2.0, "suspension": 0.5, "heave": 0.02,
                                           "traffic": 3, "sun_drift": 1.0, "low_texture": 0.2, "repetitive": 0.1,
                                           "grade": 0.04, "sway": 0.2, "blur": 0.01},
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", nargs="+", type=int, default=[10, 30, 50])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    import cv2

    from orbsfm.synth import layouts
    from orbsfm.synth.effects import Effects

    cv2.setNumThreads(1)
    out = {}
    for name, effects in SETTINGS.items():
        drive = layouts.make_drive(7001, 60, effects=Effects.from_mapping(effects))
        T = layouts.camera_poses_odometry(drive)
        layouts._render(drive, T[0], (621, 188), 0)  # warm-up
        runs = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            for i in args.frames:
                layouts._render(drive, T[i], (621, 188), i)
            runs.append((time.perf_counter() - t0) / len(args.frames))
        out[name] = round(statistics.median(runs), 4)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
