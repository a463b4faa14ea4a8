"""docs/figures/climb.png: the height a route gains, true and predicted, for the runs of one
``error_budget.py --climb-routes --keep DIR``.

    PYTHONPATH=. .venv/bin/python benchmarks/climb_figure.py DIR [--out docs/figures/climb.png] [--title TEXT]

One panel a validation route: the top row on its bump-and-grade ground (``DIR/climb``), the
bottom row on the seed's rolling ground (``DIR/prepared``). Each shows the height up the first
camera's -y against the distance travelled: the truth (black) and every kept run's prediction,
at the truth's scale (the route's length over the predicted one), as ``climb_m`` measures it.
A run whose line leaves the truth's the same way on every route leans its travel; one that
bends with the truth reads the ground.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def height_profile(poses: np.ndarray, length: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(N, 4, 4) camera-to-first-camera poses -> (distance travelled, height up -y), both (N,);
    with ``length``, both at the scale that makes the path that long."""
    step = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    scale = 1.0 if length is None else length / max(step.sum(), 1e-12)
    return np.r_[0.0, np.cumsum(step)] * scale, -poses[:, 1, 3] * scale


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=Path, help="a folder written by error_budget.py --climb-routes --keep")
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "figures" / "climb.png")
    ap.add_argument("--title", default=None, help="what the runs are (default: DIR's name)")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orbsfm.io.store import open_prepared

    runs = sorted(p for p in args.dir.iterdir() if p.is_dir() and list(p.glob("climb-seed*.npy")))
    if not runs:
        raise SystemExit(f"{args.dir}: no run with climb-seed*.npy (error_budget.py --climb-routes --keep)")
    routes = sorted(f.stem[len("climb-seed"):] for f in runs[0].glob("climb-seed*.npy"))
    fig, axes = plt.subplots(2, len(routes), figsize=(4 * len(routes), 6), sharex="col", squeeze=False)
    colours = plt.get_cmap("tab10")
    for row, (ground, prefix, stores) in enumerate((("bump-and-grade", "climb-", args.dir / "climb" / "prepared"),
                                                    ("rolling", "", args.dir / "prepared"))):
        for col, route in enumerate(routes):
            ax = axes[row, col]
            gt = open_prepared(stores / f"route_{route}.zarr").poses
            s, h = height_profile(gt)
            ax.plot(s, h, color="black", lw=2.5, label=f"truth ({h[-1]:+.2f} m)")
            for k, run in enumerate(runs):
                pred = np.load(run / f"{prefix}seed{route}.npy")
                sp, hp = height_profile(pred, s[-1])
                ax.plot(sp, hp, color=colours(k % 10), lw=1.2, label=f"{run.name} ({hp[-1]:+.2f} m)")
            ax.set_title(f"route {route}, {ground} ground", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="best")
            if col == 0:
                ax.set_ylabel("height gained (m)")
            if row == 1:
                ax.set_xlabel("distance travelled (m)")
    fig.suptitle(f"{args.title or args.dir.name}: the climb, true and predicted (at the truth's scale)", fontsize=11)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(args.out)


if __name__ == "__main__":
    main()
