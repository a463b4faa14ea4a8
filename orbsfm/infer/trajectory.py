"""Predict a sequence's trajectory with a trained PoseNet, from the stores only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from orbsfm.core.trajectory import chain
from orbsfm.data.snippets import SnippetDataset, normalize_rgb
from orbsfm.errors import InvalidValueError
from orbsfm.models.geometry import pose_vec2mat, to_homogeneous
from orbsfm.orb.dense import densify_batch


@dataclass(frozen=True)
class Prediction:
    """One sequence's prediction.

    Attributes:
        vectors: (N-1, 6) PoseNet outputs [tx, ty, tz, rx, ry, rz] for (t, t+1).
        relative: (N-1, 4, 4) T(t->t+1), maps camera-t points into camera t+1.
        poses: (N, 4, 4) camera-to-world, first = identity.
    """

    vectors: np.ndarray
    relative: np.ndarray
    poses: np.ndarray


def load_networks(checkpoint: str | Path, device: str | torch.device = "cpu"):
    """(depth_net, pose_net, options) of an orbsfm checkpoint (``weights_only`` load)."""
    from orbsfm.models.build import build_networks
    from orbsfm.train.checkpoint import load_checkpoint
    from orbsfm.train.options import RunOptions

    state = load_checkpoint(checkpoint)
    opt = RunOptions.from_mapping(state["options"])
    depth_net, pose_net = build_networks(opt)
    depth_net.load_state_dict(state["depth_net"])
    pose_net.load_state_dict(state["pose_net"])
    return depth_net.to(device), pose_net.to(device), opt


def batch_inputs(items: list[dict[str, Any]], device: torch.device | str, densify_options: dict | None = None,
                 with_orb: bool = True) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None, torch.Tensor]:
    """Collate snippets; returns (rgb in [0, 1] (B, L, 3, H, W), normalised rgb, ORB (B, L, 33, H, W) or None, K)."""
    b = torch.utils.data.default_collate(items)
    rgb = b["rgb"].to(device)
    h, w = rgb.shape[-2:]
    orb = densify_batch(b, device, h, w, **(densify_options or {})) if with_orb and "orb_xy" in b else None
    return rgb, normalize_rgb(rgb), orb, b["K"].to(device)


@torch.no_grad()
def predict_trajectory(pose_net: torch.nn.Module, pairs: SnippetDataset, device: str = "cpu",
                       batch_size: int = 8, densify_options: dict | None = None, progress: bool = False,
                       full: bool = False) -> np.ndarray | Prediction:
    """Camera-to-world poses (N, 4, 4) of one sequence (a ``Prediction`` with ``full``).

    Args:
        pairs: a SnippetDataset of ``length=2`` over ONE sequence (ORB stores
            given when the PoseNet uses ORB).

    The PoseNet's vector for (target t, reference t+1) maps camera-t points into
    camera t+1, T(t->t+1); the chain is G(t+1) = G(t) inv(T(t->t+1)).
    """
    from tqdm import tqdm

    if pairs.length != 2:
        raise InvalidValueError(f"pairs must be a SnippetDataset of length 2, got length {pairs.length}")
    pose_net.eval()
    uses_orb = getattr(pose_net, "uses_orb", True)
    vecs = []
    for start in tqdm(range(0, len(pairs), batch_size), desc="infer", unit="batch", disable=not progress):
        items = [pairs[i] for i in range(start, min(len(pairs), start + batch_size))]
        _, net_rgb, orb, _ = batch_inputs(items, device, densify_options, with_orb=uses_orb)
        vecs.append(pose_net(net_rgb.flatten(1, 2), None if orb is None else orb.flatten(1, 2)).double().cpu())
    v = torch.cat(vecs)
    rel = to_homogeneous(pose_vec2mat(v)).numpy()
    poses = chain(rel)
    return Prediction(v.numpy(), rel, poses) if full else poses
