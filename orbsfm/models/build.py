"""The DepthNet and PoseNet that network options describe (one place for both the
trainer and every stage that loads a checkpoint), and the device they run on."""

from __future__ import annotations

from pathlib import Path
from torch import nn

from orbsfm.models.options import NetworkOptions


def build_networks(options: NetworkOptions, pretrained_path: str | Path | None = None) -> tuple[nn.Module, nn.Module]:
    """(depth_net, pose_net) with the encoders, widths and PoseNet kind of ``options``.

    Args:
        options: the networks' options (a run's :class:`~orbsfm.train.options.RunOptions` holds them).
        pretrained_path: local torchvision ImageNet weights for every encoder, or None.
    """
    from orbsfm.models.depth import DepthNet
    from orbsfm.models.pose import make_posenet

    depth_net = DepthNet(options.depth_encoder, pretrained_path=pretrained_path, width=options.depth_width)
    pose_net = make_posenet(options.posenet, pretrained_path=pretrained_path, width=options.pose_width,
                            scale=options.pose_scale, antisymmetric=options.pose_antisymmetric,
                            mirror=options.pose_mirror, shared_squeeze=options.pose_shared_squeeze)
    return depth_net, pose_net


def pick_device(name: str | None = None):
    """Where a stage runs its networks, chosen one way everywhere: ``torch.device(name)``,
    or CUDA when present and no name is given, else the CPU."""
    import torch

    return torch.device(name or ("cuda" if torch.cuda.is_available() else "cpu"))
