"""docs/figures/effects.jpg: one route of the synthetic world, clean and with every effect on.

    .venv/bin/python benchmarks/effects_figure.py [--out docs/figures/effects.jpg]

Route 7001 (a validation route), frames 10, 30 and 50 at 414x125: the clean render (top
row), the same frames with every ``synthetic.effects`` knob on at the values below
(middle row), and the dynamic mask of the middle row (bottom: white on vehicles that drive).
"""

from __future__ import annotations

import argparse
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EVERY_EFFECT = {"exposure": 0.08, "noise": 2.0, "suspension": 1.0, "heave": 0.03, "traffic": 3, "sun_drift": 2.0,
                "low_texture": 0.2, "repetitive": 0.2, "grade": 0.06, "sway": 0.3, "blur": 0.03}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "figures" / "effects.jpg")
    args = ap.parse_args()

    import cv2
    import numpy as np

    from orbsfm.synth import layouts
    from orbsfm.synth.effects import Effects

    size, frames = (414, 125), (10, 30, 50)
    rows, masks = [], []
    for effects in (Effects(), Effects.from_mapping(EVERY_EFFECT)):
        drive = layouts.make_drive(7001, 60, effects=effects)
        T = layouts.camera_poses_odometry(drive)
        renders = [layouts._render(drive, T[i], size, i) for i in frames]
        rows.append(np.hstack([rgb for _, rgb in renders]))
        masks = [drive.dynamic(r) for r, _ in renders]
    rows.append(np.hstack([np.dstack([m] * 3) for m in masks]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), cv2.cvtColor(np.vstack(rows), cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 88]):
        raise SystemExit(f"{args.out}: could not write the image")
    print(args.out)


if __name__ == "__main__":
    main()
