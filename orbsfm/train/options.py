"""Options of one training run, grouped by purpose, saved beside every checkpoint."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

from orbsfm.errors import InvalidValueError, dataclass_from_mapping
from orbsfm.models.loss_options import RELEASED_LOSS, LossOptions
from orbsfm.models.options import NetworkOptions
LR_SCHEDULES = ("constant", "cosine")
FLIP_CX = ("w-1-cx", "w-cx")
DEPTH_BATCHES = ("snippet", "frame")


@dataclass(frozen=True)
class LossWeights:
    """Weights of the loss terms (paper: photometric 1, smoothness 0.1, geometry 0.5) and of
    this project's arc prior (:func:`~orbsfm.models.losses.arc_prior`; 0, the paper: off)."""

    photometric: float = 1.0
    smoothness: float = 0.1
    geometry: float = 0.5
    arc: float = 0.0

    def __post_init__(self) -> None:
        for name in ("photometric", "smoothness", "geometry", "arc"):
            if not getattr(self, name) >= 0:
                raise InvalidValueError(f"weights.{name} must be >= 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class DensifyOptions:
    """How sparse ORB becomes the 33-channel tensor (released-code quirks off)."""

    flag_value: float = 1.0
    rounding: str = "round"
    collisions: str = "max_response"


@dataclass(frozen=True)
class JitterOptions:
    """Colour jitter of the networks' inputs in training (monodepth2's augmentation): with
    probability ``p`` a snippet's frames all get one brightness, contrast, saturation and hue
    change, factors drawn uniformly from [1 - x, 1 + x] (hue: a shift in [-hue, hue] turns),
    applied in that order. The losses compare the frames as stored. ``p`` 0: off."""

    p: float = 0.0
    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2
    hue: float = 0.1

    def __post_init__(self) -> None:
        if not 0 <= self.p <= 1:
            raise InvalidValueError(f"jitter.p is a probability in [0, 1], got {self.p!r}")
        for name in ("brightness", "contrast", "saturation"):
            if not 0 <= getattr(self, name) < 1:
                raise InvalidValueError(f"jitter.{name} must be in [0, 1), got {getattr(self, name)!r}")
        if not 0 <= self.hue <= 0.5:
            raise InvalidValueError(f"jitter.hue must be in [0, 0.5], got {self.hue!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "JitterOptions":
        return dataclass_from_mapping(cls, values, "jitter option")


@dataclass(frozen=True)
class StillOptions:
    """Still pairs (this project's, not the paper's): each target frame beside a copy of itself,
    both under their own sensor noise (Gaussian, ``noise`` 8-bit levels) and gain (``exp`` of a
    normal of std ``gain``), whose true motion is none. The loss adds ``weight`` x the mean
    |pose| of these pairs over the mean |pose| of the snippet's real pairs (no gradient through
    the latter), scaled by the antisymmetric swap weight (0 while the PoseNet is order-blind).
    An ORB PoseNet sees the frame's cached ORB on both sides. ``weight`` 0: off."""

    weight: float = 0.0
    noise: float = 2.0
    gain: float = 0.05

    def __post_init__(self) -> None:
        for name in ("weight", "noise", "gain"):
            if not getattr(self, name) >= 0:
                raise InvalidValueError(f"still.{name} must be >= 0, got {getattr(self, name)!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "StillOptions":
        return dataclass_from_mapping(cls, values, "still option")


@dataclass(frozen=True)
class RunOptions(NetworkOptions):
    """One training run: its networks (:class:`~orbsfm.models.options.NetworkOptions`, the
    fields before ``antisymmetric_ramp``) and the trainer's options. Paper settings: attention
    PoseNet, ResNet-50 DepthNet, Adam 1e-4, batch 4, 200,000 iterations, horizontal flip, 832x256.

    The released code's behaviours beside this project's (``config/kitti.yaml``
    sets the released ones): ``loss`` (:class:`LossOptions`); ``flip_cx``, the
    principal point of a flipped frame, ``w-1-cx`` (the mirror of pixel centres)
    or ``w-cx`` (released); ``depth_batches``, the DepthNet run on all the
    snippets' frames as one batch (``snippet``) or on one frame position at a
    time, target first (``frame``, released: BatchNorm sees other statistics);
    ``pose_shared_squeeze`` (a network option), one 1x1 squeeze conv for both
    inputs of the attention PoseNet's decoder (released) or one conv each.
    ``arc_from``: the iteration from which ``weights.arc`` applies (this project's).
    """

    antisymmetric_ramp: tuple[int, int] = (0, 0)
    iterations: int = 200_000
    batch_size: int = 4
    lr: float = 1e-4
    warmup: int = 0
    lr_schedule: str = "constant"
    seed: int = 0
    flip: bool = True
    jitter: JitterOptions = field(default_factory=JitterOptions)
    still: StillOptions = field(default_factory=StillOptions)
    snippet_length: int = 3
    loss_scales: int = 1
    loss: LossOptions = field(default_factory=LossOptions)
    flip_cx: str = "w-1-cx"
    depth_batches: str = "snippet"
    weights: LossWeights = field(default_factory=LossWeights)
    arc_from: int = 0
    densify: DensifyOptions = field(default_factory=DensifyOptions)
    val_every: int = 1000
    best: str = "val"
    val_snippets: int = 64
    checkpoint_every: int = 1000
    num_workers: int = 2
    amp: bool = False
    pretrained: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "antisymmetric_ramp", tuple(int(v) for v in self.antisymmetric_ramp))
        if len(self.antisymmetric_ramp) != 2 or not 0 <= self.antisymmetric_ramp[0] <= self.antisymmetric_ramp[1]:
            raise InvalidValueError(f"antisymmetric_ramp must be [start, end] iterations, 0 <= start <= end, "
                             f"got {self.antisymmetric_ramp!r}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise InvalidValueError(f"lr_schedule must be one of {LR_SCHEDULES}, got {self.lr_schedule!r}")
        if not self.lr > 0:
            raise InvalidValueError(f"lr must be positive, got {self.lr}")
        if self.warmup < 0:
            raise InvalidValueError(f"warmup must be >= 0 iterations, got {self.warmup}")
        if self.best not in ("val", "last"):
            raise InvalidValueError(f"best must be 'val' (lowest validation loss) or 'last', got {self.best!r}")
        if not 1 <= self.loss_scales <= 4:
            raise InvalidValueError(f"loss_scales must be 1..4 (the DepthNet's output scales), got {self.loss_scales}")
        if self.flip_cx not in FLIP_CX:
            raise InvalidValueError(f"flip_cx must be one of {FLIP_CX}, got {self.flip_cx!r}")
        if self.depth_batches not in DEPTH_BATCHES:
            raise InvalidValueError(f"depth_batches must be one of {DEPTH_BATCHES}, got {self.depth_batches!r}")
        if self.snippet_length != 3:
            raise InvalidValueError("training snippets have 3 frames (target in the middle)")
        if not isinstance(self.arc_from, int) or self.arc_from < 0:
            raise InvalidValueError(f"arc_from must be an integer >= 0 iterations, got {self.arc_from!r}")
        if min(self.iterations, self.batch_size, self.val_every, self.checkpoint_every) < 1:
            raise InvalidValueError("iterations, batch_size, val_every and checkpoint_every must be positive")

    def lr_at(self, iteration: int) -> float:
        """Learning rate of step ``iteration`` (0-based): a linear warm-up over
        ``warmup`` steps, then constant or a cosine decay to 0 at ``iterations``.
        A pure function of the iteration, so a resumed run steps as an unbroken one."""
        if iteration < self.warmup:
            return self.lr * (iteration + 1) / self.warmup
        if self.lr_schedule == "cosine":
            span = max(1, self.iterations - self.warmup)
            return self.lr * 0.5 * (1 + math.cos(math.pi * min(1.0, (iteration - self.warmup) / span)))
        return self.lr

    def swap_weight_at(self, iteration: int) -> float:
        """lambda of an antisymmetric PoseNet at step ``iteration``: 0 until
        ``antisymmetric_ramp[0]``, then linear to 1 at ``antisymmetric_ramp[1]``.
        Below 1 the network may keep an order-blind bias (a mean forward motion),
        which bootstraps depth; at 1, and in every stage after training, it may not."""
        start, end = self.antisymmetric_ramp
        if iteration >= end:
            return 1.0
        return 0.0 if iteration < start else (iteration - start) / (end - start)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "RunOptions":
        values = dict(values)
        if "auto_mask" in values:  # checkpoints written before the loss options had their own group
            values["loss"] = {**values.get("loss", {}), "auto_mask": values.pop("auto_mask")}
        return dataclass_from_mapping(cls, values, "training option",
                                      {"weights": LossWeights, "densify": DensifyOptions, "loss": LossOptions,
                                       "jitter": JitterOptions, "still": StillOptions})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# The released code's training behaviours (scripts/train.sh of SG-VO @ 1502032), as overrides of
# the options: what config/kitti.yaml sets and import-checkpoint records for the released weights.
RELEASED_TRAINING: dict[str, Any] = {
    "loss": RELEASED_LOSS, "flip_cx": "w-cx", "depth_batches": "frame", "pose_shared_squeeze": True,
    "densify": DensifyOptions(flag_value=1 / 255, rounding="trunc", collisions="last"),
}
