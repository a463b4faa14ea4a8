"""Top view of a sequence's ground truth and every method's trajectory (the paper's Fig. 6)."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from orbsfm.core.trajectory import align, relative_to_first
from orbsfm.errors import InvalidValueError
from orbsfm.protocol import PAPER_ALIGNMENT
from orbsfm.io.atomic import atomic_path


def save_figure(fig, out: str | Path) -> None:
    """Write a matplotlib figure as PNG to a temporary name, then rename it."""
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")


def plot_trajectories(gt: np.ndarray, predictions: Mapping[str, np.ndarray], out: str | Path, *,
                      align_mode: str = PAPER_ALIGNMENT, title: str = "") -> dict[str, float]:
    """Plot x-z (top view) of ground truth and predictions, each aligned as evaluated.

    Args:
        gt: (N, 4, 4) camera-to-world ground truth.
        predictions: label -> (N, 4, 4) camera-to-world prediction.
        align_mode: the evaluation's alignment (paper: 7dof), so the plot shows
            what ATE measures.

    Returns:
        label -> ATE (m) under that alignment, as printed in the legend.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = relative_to_first(gt)[:, :3, 3]
    fig, ax = plt.subplots(figsize=(5.5, 5.0))
    ax.plot(g[:, 0], g[:, 2], color="black", lw=2.2, label="ground truth")
    ates = {}
    styles = {"constant velocity": dict(color="0.55", ls=":", lw=1.5)}
    for label, pred in predictions.items():
        if len(pred) != len(gt):
            raise InvalidValueError(f"{label}: {len(pred)} poses for {len(gt)} ground-truth poses")
        p = align(pred, gt, align_mode)[:, :3, 3]
        ates[label] = float(np.sqrt(((p - g) ** 2).sum(1).mean()))
        ax.plot(p[:, 0], p[:, 2], label=f"{label} (ATE {ates[label]:.2f} m)", **styles.get(label, dict(lw=1.4)))
    ax.plot(g[0, 0], g[0, 2], "ko", ms=6)
    ax.annotate("start", (g[0, 0], g[0, 2]), textcoords="offset points", xytext=(6, -10), fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.grid(True, lw=0.3)
    ax.set_title(title or "trajectories", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    save_figure(fig, out)
    plt.close(fig)
    return ates
