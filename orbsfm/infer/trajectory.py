"""Predict a sequence's trajectory with a trained PoseNet, from the stores only."""

from __future__ import annotations

import numpy as np
import torch

from orbsfm.core.trajectory import chain
from orbsfm.data.snippets import SnippetDataset, normalize_rgb
from orbsfm.models.geometry import pose_vec2mat, to_homogeneous
from orbsfm.orb.dense import densify


@torch.no_grad()
def predict_trajectory(pose_net: torch.nn.Module, pairs: SnippetDataset, device: str = "cpu",
                       batch_size: int = 8, densify_options: dict | None = None) -> np.ndarray:
    """Camera-to-world poses (N, 4, 4) of one sequence.

    Args:
        pairs: a SnippetDataset of ``length=2`` over ONE sequence (ORB stores
            given when the PoseNet uses ORB).

    The PoseNet's vector for (target t, reference t+1) maps camera-t points into
    camera t+1, T(t->t+1); the chain is G(t+1) = G(t) inv(T(t->t+1)).
    """
    pose_net.eval()
    rel = []
    for start in range(0, len(pairs), batch_size):
        items = [pairs[i] for i in range(start, min(len(pairs), start + batch_size))]
        b = torch.utils.data.default_collate(items)
        rgb = normalize_rgb(b["rgb"].to(device))  # (B, 2, 3, H, W)
        orb = None
        if "orb_xy" in b and getattr(pose_net, "uses_orb", True):
            h, w = rgb.shape[-2:]
            flat = lambda k: b[k].flatten(0, 1).to(device)
            orb = densify(flat("orb_xy"), flat("orb_descriptors"), flat("orb_response"), flat("orb_count"),
                          h, w, **(densify_options or {})).view(len(items), 2, 33, h, w).flatten(1, 2)
        vec = pose_net(rgb.flatten(1, 2), orb)
        rel.append(to_homogeneous(pose_vec2mat(vec)).double().cpu().numpy())
    return chain(np.concatenate(rel))
