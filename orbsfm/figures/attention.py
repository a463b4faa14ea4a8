"""Where the attention PoseNet looks (the paper's Figs. 4 and 5).

The cross-attention's weights (B, heads, queries, keys) are averaged over the
8 heads and over the ORB queries, which leaves one weight per RGB key: a map
on the layer-4 feature grid (8x26 at 832x256, 2x4 at 128x64), resized onto
the frame (bilinear) and drawn over it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from orbsfm.errors import InvalidValueError


def attention_map(weights: torch.Tensor, grid: tuple[int, int], size: tuple[int, int]) -> torch.Tensor:
    """Attention weights -> a map over the frame.

    Args:
        weights: (B, heads, Q, K) with K = grid height x grid width.
        grid: (h, w) of the key feature map.
        size: (H, W) of the frame.

    Returns:
        (B, H, W), each map rescaled to [0, 1].
    """
    if weights.ndim != 4:
        raise InvalidValueError(f"weights must be (B, heads, Q, K), got shape {tuple(weights.shape)}")
    h, w = grid
    if weights.shape[-1] != h * w:
        raise InvalidValueError(f"{weights.shape[-1]} keys do not make a {h}x{w} grid")
    m = weights.mean(dim=(1, 2)).reshape(-1, 1, h, w)
    m = F.interpolate(m, size=size, mode="bilinear", align_corners=False)[:, 0]
    lo = m.flatten(1).min(1).values[:, None, None]
    hi = m.flatten(1).max(1).values[:, None, None]
    return (m - lo) / (hi - lo).clamp_min(1e-12)


@torch.no_grad()
def pair_attention(pose_net: torch.nn.Module, store: str | Path, orb: str | Path, first: int, gap: int,
                   densify_options: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frame n as uint8 (H, W, 3), its map (H, W) in [0, 1], raw mean weights on the grid) for frames n, n+gap."""
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import batch_inputs

    ds = SnippetDataset([store], [orb], length=gap + 1)
    if not 0 <= first < len(ds):
        raise InvalidValueError(f"{store}: frame {first} with a gap of {gap} is beyond the {len(ds) + gap} frames")
    rgb, net_rgb, dense, _ = batch_inputs([ds[first]], "cpu", densify_options, with_orb=True)
    ends = [0, gap]
    pose_net.eval()
    _, weights = pose_net(net_rgb[:, ends].flatten(1, 2), dense[:, ends].flatten(1, 2), return_attention=True)
    H, W = rgb.shape[-2:]
    grid = (-(-H // 32), -(-W // 32))
    amap = attention_map(weights, grid, (H, W))[0].numpy()
    frame = (rgb[0, 0].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    return frame, amap, weights.mean(dim=(1, 2))[0].reshape(grid).numpy()


def plot_attention(pose_net: torch.nn.Module, store: str | Path, orb: str | Path, frames: Sequence[int],
                   intervals: Sequence[int], out: str | Path, *, title: str = "",
                   densify_options: dict | None = None) -> dict[str, list]:
    """Row 1: overlays on frames n (pairs n, n+1; Fig. 4). Row 2: frame n0 paired with n0+k (Fig. 5).

    Returns:
        {"frames": [[n, n+1, grid weights], ...], "intervals": [[n0, n0+k, grid weights], ...]}.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orbsfm.figures.trajectories import save_figure

    cols = max(len(frames), len(intervals))
    fig, axes = plt.subplots(2, cols, figsize=(3.2 * cols, 2.6), squeeze=False)
    found: dict[str, list] = {"frames": [], "intervals": []}
    rows = [("frames", [(n, 1) for n in frames]), ("intervals", [(frames[0], k) for k in intervals])]
    for r, (kind, pairs) in enumerate(rows):
        for c in range(cols):
            ax = axes[r][c]
            ax.axis("off")
            if c >= len(pairs):
                continue
            n, k = pairs[c]
            frame, amap, grid = pair_attention(pose_net, store, orb, n, k, densify_options)
            ax.imshow(frame)
            ax.imshow(amap, cmap="jet", alpha=0.45, vmin=0, vmax=1)
            ax.set_title(f"frames {n} and {n + k} (weights {grid.min():.3f}-{grid.max():.3f})", fontsize=7)
            found[kind].append([n, n + k, grid.round(6).tolist()])
    axes[0][0].text(-0.06, 0.5, "n, n+1", transform=axes[0][0].transAxes, rotation=90, va="center", ha="right", fontsize=8)
    axes[1][0].text(-0.06, 0.5, f"{frames[0]}, {frames[0]}+k", transform=axes[1][0].transAxes, rotation=90,
                    va="center", ha="right", fontsize=8)
    fig.suptitle((title + ": " if title else "") + "attention over RGB keys, mean of heads and ORB queries "
                 "(each map scaled to its own range)", fontsize=9)
    save_figure(fig, out)
    plt.close(fig)
    return found
