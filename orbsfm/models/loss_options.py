"""How the self-supervised loss is computed: every place where the released code
(SG-VO @ 1502032, SC-SfMLearner's ``loss_functions.py`` and ``inverse_warp.py``)
and this project's own choice differ is one named option here. No torch here:
the training options and the SOA options (whose hash names a folder) hold it.

``config/kitti.yaml`` sets :data:`RELEASED_LOSS` (the loss the paper's models
were trained with); the defaults are this project's choices, each of which the
README's "Released behaviours" table explains.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

from orbsfm.errors import InvalidValueError, dataclass_from_mapping

LOSS_IMAGES = ("unit", "normalised")
GRIDS = ("aligned", "half_pixel")
IN_IMAGE = ("tolerant", "strict")
PADDINGS = ("border", "zeros")
ZEROS_OUTSIDE = ("bilinear", "exact")
SMOOTH_ON = ("disparity", "depth")
SCALE_MODES = ("images", "upsampled_depth")


@dataclass(frozen=True)
class LossOptions:
    """The photometric, geometry and smoothness terms' behaviours (paper eq. 1-5).

    Attributes:
        images: the frames the loss compares: ``unit`` ([0, 1], what the SSIM
            constants C1 = 0.01^2, C2 = 0.03^2 were made for) or ``normalised``
            ((x - 0.45) / 0.225, the networks' input: released). L1, its
            [0, 1] clamp, SSIM and the smoothness edge weights all act on them.
        ssim: 0.15 L1 + 0.85 SSIM (else L1 alone).
        self_mask: weight the photometric error by 1 - depth difference.
        auto_mask: drop pixels the warp does not improve (warped error not below
            the error against the unwarped reference).
        still_share: with ``auto_mask``, a sample whose auto-mask keeps less than this
            share of its in-image pixels is taken for a still camera and keeps them all
            (0: off). On a still pair the auto-mask drops every static pixel, which the
            warp cannot improve, and leaves what moves in view: the loss then teaches the
            PoseNet to follow a crossing vehicle (this project's option; the effects world).
        still_share_from: the training iteration from which ``still_share`` applies (before
            it, the auto-mask alone: early on the warp is poor and many moving pairs keep
            few pixels too).
        identity_clamp: clamp the unwarped error to [0, 1] as the warped one is
            (released: only the warped one; a no-op on ``unit`` images).
        grid: ``aligned`` (pixel centres at integers, ``align_corners=True``)
            or ``half_pixel`` (coordinates normalised for ``align_corners=True``
            but sampled with ``align_corners=False``: released, half a pixel off).
        in_image: ``tolerant`` (inside the image up to 1e-3 px, and in front of the
            camera, z > 1e-3) or ``strict`` (inside [0, W-1] x [0, H-1] exactly,
            z clamped at 1e-3 and not tested: released).
        padding: grid_sample's padding for samples outside the image (released
            ``train.sh``: border).
        zeros_outside: with zeros padding, ``bilinear`` (a sample straddling the
            border mixes with 0) or ``exact`` (an out-of-range coordinate is moved
            to 2: the sample is exactly 0; released).
        smooth: the edge-aware smoothness acts on mean-normalised ``disparity``
            or ``depth`` (released: ``1 / disp``, DESIGN.md section 6).
        min_mask_entries: a masked mean counts only when the mask has more than
            this many entries (the photometric mask counted over the 3 colour
            channels), else it is 0 with no gradient (released: 10,000; 0 = any
            non-empty mask).
        scale_mode: with ``loss_scales`` > 1, ``images`` (the frames and K
            downsampled to each scale, smoothness at every scale divided by 2^s,
            the scales averaged: SfMLearner) or ``upsampled_depth`` (each scale's
            depth upsampled to full size, the scales summed, smoothness at scale 0
            only: released).
    """

    images: str = "unit"
    ssim: bool = True
    self_mask: bool = True
    auto_mask: bool = True
    still_share: float = 0.0
    still_share_from: int = 0
    identity_clamp: bool = True
    grid: str = "aligned"
    in_image: str = "tolerant"
    padding: str = "border"
    zeros_outside: str = "bilinear"
    smooth: str = "disparity"
    min_mask_entries: int = 0
    scale_mode: str = "images"

    def __post_init__(self) -> None:
        for name, allowed in (("images", LOSS_IMAGES), ("grid", GRIDS), ("in_image", IN_IMAGE),
                              ("padding", PADDINGS), ("zeros_outside", ZEROS_OUTSIDE), ("smooth", SMOOTH_ON),
                              ("scale_mode", SCALE_MODES)):
            if getattr(self, name) not in allowed:
                raise InvalidValueError(f"loss option {name} must be one of {allowed}, got {getattr(self, name)!r}")
        if not 0.0 <= float(self.still_share) < 1.0:
            raise InvalidValueError(f"loss option still_share must be in [0, 1), got {self.still_share!r}")
        if not isinstance(self.still_share_from, int) or self.still_share_from < 0:
            raise InvalidValueError(
                f"loss option still_share_from must be an integer >= 0, got {self.still_share_from!r}")
        if not isinstance(self.min_mask_entries, int) or self.min_mask_entries < 0:
            raise InvalidValueError(f"loss option min_mask_entries must be an integer >= 0, got {self.min_mask_entries!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "LossOptions":
        return dataclass_from_mapping(cls, values, "loss option")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def pair_options(self, iteration: int | None = None) -> dict[str, Any]:
        """The keywords of :func:`orbsfm.models.losses.pair_loss` (everything but ``images``,
        ``scale_mode`` and ``still_share_from``) at training ``iteration`` (None: any, as set)."""
        out = self.to_dict()
        del out["images"], out["scale_mode"], out["still_share_from"]
        if iteration is not None and iteration < self.still_share_from:
            out["still_share"] = 0.0
        return out


# The released code's loss as scripts/train.sh and scripts/test_kitti_vo_online.sh run it.
RELEASED_LOSS = LossOptions(images="normalised", identity_clamp=False, grid="half_pixel", in_image="strict",
                            padding="border", zeros_outside="exact", smooth="depth", min_mask_entries=10_000,
                            scale_mode="upsampled_depth")
