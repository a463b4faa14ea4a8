"""The DepthNet and PoseNet a training run's options describe (one place for both
the trainer and every stage that loads a checkpoint)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from torch import nn

if TYPE_CHECKING:
    from orbsfm.train.options import RunOptions


def build_networks(options: "RunOptions", pretrained_path: str | Path | None = None) -> tuple[nn.Module, nn.Module]:
    """(depth_net, pose_net) with the encoders, widths and PoseNet kind of ``options``.

    Args:
        options: the run's options (``depth_encoder``, ``depth_width``, ``posenet``, ``pose_width``).
        pretrained_path: local torchvision ImageNet weights for every encoder, or None.
    """
    from orbsfm.models.depth import DepthNet
    from orbsfm.models.pose import make_posenet

    depth_net = DepthNet(options.depth_encoder, pretrained_path=pretrained_path, width=options.depth_width)
    pose_net = make_posenet(options.posenet, pretrained_path=pretrained_path, width=options.pose_width,
                            scale=options.pose_scale, antisymmetric=options.pose_antisymmetric,
                            mirror=options.pose_mirror, shared_squeeze=options.pose_shared_squeeze)
    return depth_net, pose_net
