"""What a DepthNet and a PoseNet are: the network options, owned by the networks.

A training run's options (:class:`orbsfm.train.options.RunOptions`) hold these
and add the trainer's own; every stage that loads a checkpoint rebuilds the
networks from them (:func:`orbsfm.models.build.build_networks`).
"""

from __future__ import annotations

from dataclasses import dataclass

from orbsfm.errors import InvalidValueError

POSENETS = ("baseline", "concat", "attention")


@dataclass(frozen=True)
class NetworkOptions:
    """The two networks of a run. Paper settings: the attention PoseNet and a ResNet-50 DepthNet,
    full width, SC-SfMLearner's 0.01 output factors.

    ``depth_width`` and ``pose_width`` scale the ResNet-18 BasicBlock stacks and
    decoders; ``pose_scale`` is [translation, rotation] of the PoseNet's output;
    ``pose_antisymmetric`` and ``pose_mirror`` make pose(s, t) = -pose(t, s) and
    the mirrored motion of mirrored frames hold by construction;
    ``pose_shared_squeeze`` gives the attention PoseNet's decoder one 1x1 squeeze
    conv for both its inputs (released) instead of one each.
    """

    posenet: str = "attention"
    depth_encoder: int = 50
    depth_width: float = 1.0
    pose_width: float = 1.0
    pose_scale: tuple[float, float] = (0.01, 0.01)
    pose_antisymmetric: bool = False
    pose_mirror: bool = False
    pose_shared_squeeze: bool = False

    def __post_init__(self) -> None:
        if self.posenet not in POSENETS:
            raise InvalidValueError(f"posenet must be one of {POSENETS}, got {self.posenet!r}")
        if self.depth_encoder not in (18, 50):
            raise InvalidValueError(f"depth_encoder must be 18 or 50, got {self.depth_encoder}")
        if self.depth_width != 1.0 and self.depth_encoder != 18:
            raise InvalidValueError(f"depth_width applies to the ResNet-18 DepthNet only, got depth_encoder {self.depth_encoder}")
        object.__setattr__(self, "pose_scale", tuple(float(v) for v in self.pose_scale))
        if len(self.pose_scale) != 2 or min(self.pose_scale) <= 0:
            raise InvalidValueError(f"pose_scale must be [translation, rotation], both > 0, got {self.pose_scale!r}")

    @property
    def uses_orb(self) -> bool:
        return self.posenet != "baseline"
