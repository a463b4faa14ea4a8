"""Self-supervised losses of ORB-SfMLearner (SC-SfMLearner's, single scale).

Images are expected in a ~[0, 1] range (the SSIM constants C1 = 0.01^2 and
C2 = 0.03^2 assume it); the released code feeds the networks' normalised frames
instead, and that and its other behaviours are the keywords of :func:`pair_loss`
(:class:`orbsfm.models.loss_options.LossOptions` names and documents each).
Pose vectors follow :mod:`orbsfm.models.geometry`: a target -> reference vector
maps target-camera points into the reference camera.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from orbsfm.errors import InvalidValueError
from orbsfm.models.geometry import check_shape, euler2mat, inverse_warp_depth

PHOTO_WEIGHT = 1.0
SMOOTH_WEIGHT = 0.1
GEOMETRY_WEIGHT = 0.5
SSIM_WEIGHT = 0.85
L1_WEIGHT = 0.15


def box_mean3(x: torch.Tensor) -> torch.Tensor:
    """3x3 mean, stride 1, no padding: (B, C, H, W) -> (B, C, H - 2, W - 2).

    A depthwise convolution with weights 1/9: the arithmetic of ``avg_pool2d(x, 3, 1)``
    up to rounding, 5x faster on the CPU (docs/BENCHMARKS.md, "The SSIM window").
    """
    c = x.shape[1]
    return F.conv2d(x, x.new_full((c, 1, 3, 3), 1.0 / 9.0), groups=c)


class SSIM(nn.Module):
    """Per-pixel SSIM dissimilarity ``clamp((1 - SSIM) / 2, 0, 1)``.

    3x3 mean (:func:`box_mean3`) over a 1-pixel reflection-padded input,
    C1 = 0.01^2, C2 = 0.03^2 (monodepth2 / SC-SfMLearner, who pool with ``AvgPool2d(3, 1)``).

    forward(x (B, C, H, W), y (B, C, H, W)) -> (B, C, H, W) in [0, 1].
    """

    def __init__(self) -> None:
        super().__init__()
        self.refl = nn.ReflectionPad2d(1)
        self.C1 = 0.01**2
        self.C2 = 0.03**2

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        check_shape("x", x, "(B, C, H, W)", 4)
        if y.shape != x.shape:
            raise InvalidValueError(f"y must have the shape of x {tuple(x.shape)} (B, C, H, W), got {tuple(y.shape)}")
        x, y = self.refl(x), self.refl(y)
        # the five local means in one pass: E[x], E[y], E[x^2], E[y^2], E[xy]
        mu_x, mu_y, xx, yy, xy = box_mean3(torch.cat([x, y, x * x, y * y, x * y], 1)).chunk(5, 1)
        sigma_x = xx - mu_x**2
        sigma_y = yy - mu_y**2
        sigma_xy = xy - mu_x * mu_y
        n = (2 * mu_x * mu_y + self.C1) * (2 * sigma_xy + self.C2)
        d = (mu_x**2 + mu_y**2 + self.C1) * (sigma_x + sigma_y + self.C2)
        return torch.clamp((1 - n / d) / 2, 0, 1)


_SSIM = SSIM()


def _check_pair(a: str, x: torch.Tensor, b: str, y: torch.Tensor, expected: str) -> None:
    check_shape(a, x, expected, 4)
    if not isinstance(y, torch.Tensor) or y.shape != x.shape:
        got = tuple(y.shape) if isinstance(y, torch.Tensor) else type(y).__name__
        raise InvalidValueError(f"{b} must have the shape of {a} {tuple(x.shape)} {expected}, got {got}")


def l1_error(target: torch.Tensor, projected: torch.Tensor, clamp: bool = True) -> torch.Tensor:
    """``mean_c clamp(|target - projected|, 0, 1)`` (without ``clamp``: ``mean_c |target - projected|``):
    (B, C, H, W) x2 -> (B, 1, H, W)."""
    _check_pair("target", target, "projected", projected, "(B, C, H, W)")
    diff = (target - projected).abs()
    return (diff.clamp(0, 1) if clamp else diff).mean(1, keepdim=True)


def photometric_error(target: torch.Tensor, projected: torch.Tensor, use_ssim: bool = True) -> torch.Tensor:
    """Per-pixel photometric error.

    Args:
        target, projected: (B, C, H, W).
        use_ssim: False gives the L1 term alone.

    Returns:
        (B, 1, H, W) = ``0.15 mean_c clamp(|diff|, 0, 1) + 0.85 mean_c SSIM(target, projected)``.
    """
    l1 = l1_error(target, projected)
    if not use_ssim:
        return l1
    return L1_WEIGHT * l1 + SSIM_WEIGHT * _SSIM(target, projected).mean(1, keepdim=True)


def geometry_consistency(projected_depth: torch.Tensor, sampled_ref_depth: torch.Tensor) -> torch.Tensor:
    """SC-SfMLearner's depth difference ``clamp(|Dp - Dc| / (Dp + Dc), 0, 1)``.

    Args:
        projected_depth: (B, 1, H, W) z of the target points in the reference camera.
        sampled_ref_depth: (B, 1, H, W) reference depth sampled at their projections.

    Returns:
        (B, 1, H, W) in [0, 1] (the denominator is floored at 1e-7).
    """
    _check_pair("projected_depth", projected_depth, "sampled_ref_depth", sampled_ref_depth, "(B, 1, H, W)")
    if projected_depth.shape[1] != 1:
        raise InvalidValueError(f"projected_depth must have shape (B, 1, H, W), got {tuple(projected_depth.shape)}")
    diff = (projected_depth - sampled_ref_depth).abs() / (projected_depth + sampled_ref_depth).clamp(min=1e-7)
    return diff.clamp(0, 1)


def arc_prior(poses: torch.Tensor) -> torch.Tensor:
    """How far the translations leave the arcs that their rotations imply (this project's prior,
    not the paper's; ``weights.arc``): a scalar.

    A vehicle that neither slides nor hops moves, between two frames, along a circular arc whose
    chord is the forward axis turned by half the rotation (Scaramuzza et al., ICRA 2009, the
    1-point model, here in 3D): ``t`` parallel to ``d = R(r / 2) e_z``. The prior is the mean
    squared part of ``t`` across that line over the mean ``|t|^2``: each pose's ``sin^2`` of its
    angle to the line, weighted by its ``|t|^2`` (the weights without gradient, nor ``r``). So the
    gradient only turns each translation towards its rotation's arc: it never moves the rotation
    towards the translation, nor any length. (Over a denominator without gradient, every
    translation pays less by shrinking together, which on 2 of 5 seeds took the PoseNet to zero
    motion; with the weights' gradient, a translation off its arc pays less by shrinking.) Forward
    and backward along the line cost nothing, so the direction of travel is still learned; the
    scale too. ``R(r / 2)`` takes half the Euler angles: the half rotation to second order in the
    frame-to-frame angle.

    Args:
        poses: (N, 6) pose vectors [tx, ty, tz, rx, ry, rz] (:mod:`orbsfm.models.geometry`).

    Returns:
        () in [0, 1]: 0 when every translation lies on its arc's chord, 1 when every one is
        square to it (the denominator is floored at 1e-12).
    """
    check_shape("poses", poses, "(N, 6)", 2, {1: 6})
    t = poses[:, :3]
    d = euler2mat(poses[:, 3:].detach() / 2)[:, :, 2]
    length2 = (t ** 2).sum(1)
    sin2 = (torch.linalg.cross(t, d, dim=1) ** 2).sum(1) / length2.clamp(min=1e-30)
    weight = length2.detach()
    return (weight * sin2).sum() / weight.sum().clamp(min=1e-12)


def self_discovered_mask(depth_diff: torch.Tensor) -> torch.Tensor:
    """``1 - depth_diff``: (B, 1, H, W) -> (B, 1, H, W) weights in [0, 1]."""
    return 1 - depth_diff


def auto_mask(warped_error: torch.Tensor, identity_error: torch.Tensor) -> torch.Tensor:
    """Pixels where the warped error is strictly lower than the un-warped one.

    Args:
        warped_error: (B, 1, H, W) error of target vs warped reference.
        identity_error: (B, 1, H, W) error of target vs the reference itself.

    Returns:
        (B, 1, H, W) bool.
    """
    _check_pair("warped_error", warped_error, "identity_error", identity_error, "(B, 1, H, W)")
    return warped_error < identity_error


_auto_mask = auto_mask  # pair_loss's ``auto_mask`` flag shadows the function name


def edge_aware_smoothness(disp: torch.Tensor, img: torch.Tensor) -> torch.Tensor:
    """Edge-aware smoothness of a mean-normalised map (monodepth2 / SC-SfMLearner).

    ``d = disp / (mean_hw(disp) + 1e-7)``;
    loss = mean(|dx d| exp(-mean_c |dx img|)) + mean(|dy d| exp(-mean_c |dy img|)).

    Args:
        disp: (B, 1, H, W) disparity (monodepth2), or depth (what the released code passes).
        img: (B, C, H, W) image of the same view.

    Returns:
        scalar.
    """
    check_shape("disp", disp, "(B, 1, H, W)", 4, {1: 1})
    b, _, h, w = disp.shape
    check_shape("img", img, f"(B, C, {h}, {w}) with B = {b}", 4, {0: b, 2: h, 3: w})
    d = disp / (disp.mean((2, 3), keepdim=True) + 1e-7)
    gdx = (d[..., :, :-1] - d[..., :, 1:]).abs()
    gdy = (d[..., :-1, :] - d[..., 1:, :]).abs()
    gix = (img[..., :, :-1] - img[..., :, 1:]).abs().mean(1, keepdim=True)
    giy = (img[..., :-1, :] - img[..., 1:, :]).abs().mean(1, keepdim=True)
    return (gdx * torch.exp(-gix)).mean() + (gdy * torch.exp(-giy)).mean()


def mean_on_mask(x: torch.Tensor, mask: torch.Tensor, min_entries: int = 0, channels: int = 1) -> torch.Tensor:
    """Mean of ``x`` (B, 1, H, W) over ``mask`` (B, 1, H, W) bool.

    The mask counts ``channels`` entries a pixel (the released code expands the
    photometric mask to the 3 colour channels before counting). With no more
    than ``min_entries`` entries the mean is 0: with ``min_entries`` 0 (an empty
    mask) a zero that keeps the graph; above 0 a constant with no gradient (the
    released code's 10,000-entry rule).
    """
    sel = torch.where(mask, x, torch.zeros_like(x))
    count = mask.sum()
    if min_entries and int(count) * channels <= min_entries:
        return x.new_zeros(())
    if count == 0:
        return sel.sum() * 0.0
    return sel.sum() / count


def pair_loss(
    tgt_img: torch.Tensor,
    ref_img: torch.Tensor,
    tgt_depth: torch.Tensor,
    ref_depth: torch.Tensor,
    pose: torch.Tensor,
    K: torch.Tensor,
    *,
    ssim: bool = True,
    auto_mask: bool = True,
    still_share: float = 0.0,
    self_mask: bool = True,
    identity_clamp: bool = True,
    grid: str = "aligned",
    in_image: str = "tolerant",
    padding: str = "border",
    zeros_outside: str = "bilinear",
    smooth: str = "disparity",
    min_mask_entries: int = 0,
) -> tuple[torch.Tensor, torch.Tensor]:
    """SC-SfMLearner's ``compute_pairwise_loss`` (one direction, one scale).

    Warps ``ref_img`` into the target with ``tgt_depth`` and ``pose``; with
    ``diff_depth = geometry_consistency(projected_depth, sampled ref_depth)``:

    * mask = in the image (``in_image``), and with ``auto_mask`` also
      ``l1_error(tgt, warped) < l1_error(tgt, ref)`` (L1 only, as SC-SfMLearner;
      the second clamped only with ``identity_clamp``); with ``still_share`` > 0 a
      sample whose auto-mask keeps less than that share of its in-image pixels keeps
      them all (a still camera: its static pixels are what says "no motion");
    * photo = photometric_error(tgt, warped), times ``1 - diff_depth`` with ``self_mask``;
    * both returned as their mean over the mask (:func:`mean_on_mask`, with
      ``min_mask_entries``; the photometric mask counted over the colour channels).

    The keywords are :class:`orbsfm.models.loss_options.LossOptions`'s (``smooth``
    is accepted and not used here, so one dict of options serves every call).

    Args:
        tgt_img, ref_img: (B, 3, H, W).
        tgt_depth, ref_depth: (B, 1, H, W).
        pose: (B, 6) target -> reference.
        K: (B, 3, 3).

    Returns:
        (photo_loss, geometry_loss), scalars.
    """
    check_shape("tgt_img", tgt_img, "(B, 3, H, W)", 4, {1: 3})
    _check_pair("tgt_img", tgt_img, "ref_img", ref_img, "(B, 3, H, W)")
    b, c, h, w = tgt_img.shape
    check_shape("tgt_depth", tgt_depth, f"(B, 1, {h}, {w}) with B = {b}", 4, {0: b, 1: 1, 2: h, 3: w})
    warped, valid, z, sampled = inverse_warp_depth(ref_img, tgt_depth, ref_depth, pose, K, padding, grid=grid,
                                                   in_image=in_image, zeros_outside=zeros_outside)
    diff_depth = geometry_consistency(z, sampled)
    mask = valid
    if auto_mask:
        improved = _auto_mask(l1_error(tgt_img, warped), l1_error(tgt_img, ref_img, identity_clamp))
        if still_share > 0:
            kept = (valid & improved).flatten(1).sum(1) / valid.flatten(1).sum(1).clamp_min(1)
            improved = improved | (kept < still_share).view(-1, 1, 1, 1)
        mask = mask & improved
    photo = photometric_error(tgt_img, warped, ssim)
    if self_mask:
        photo = photo * self_discovered_mask(diff_depth)
    return (mean_on_mask(photo, mask, min_mask_entries, channels=c),
            mean_on_mask(diff_depth, mask, min_mask_entries))


def _poses(poses, poses_inv) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
    if isinstance(poses, Mapping):
        if poses_inv is not None:
            raise InvalidValueError("give the inverse poses inside the poses dict or as poses_inv, not both")
        try:
            fwd = [poses["tgt_to_ref0"], poses["tgt_to_ref2"]]
            inv = [poses["ref0_to_tgt"], poses["ref2_to_tgt"]]
        except KeyError as e:
            raise InvalidValueError(
                "poses dict needs keys 'tgt_to_ref0', 'tgt_to_ref2', 'ref0_to_tgt', 'ref2_to_tgt' (each (B, 6))"
            ) from e
        return fwd, inv
    if poses_inv is None:
        raise InvalidValueError("poses_inv (ref -> target vectors) is required unless poses is a dict")

    def as_list(p, name: str) -> list[torch.Tensor]:
        if isinstance(p, torch.Tensor):
            if p.dim() != 3 or p.shape[1] != 2 or p.shape[2] != 6:
                raise InvalidValueError(f"{name} must have shape (B, 2, 6) or be a list of two (B, 6), got {tuple(p.shape)}")
            return [p[:, 0], p[:, 1]]
        if not isinstance(p, Sequence) or len(p) != 2:
            raise InvalidValueError(f"{name} must have shape (B, 2, 6) or be a list of two (B, 6)")
        return list(p)

    return as_list(poses, "poses"), as_list(poses_inv, "poses_inv")


def snippet_loss(
    imgs: torch.Tensor,
    depths: torch.Tensor,
    poses,
    K: torch.Tensor,
    poses_inv=None,
    weights: tuple[float, float, float] = (PHOTO_WEIGHT, SMOOTH_WEIGHT, GEOMETRY_WEIGHT),
    **options: Any,
) -> dict[str, torch.Tensor]:
    """Loss of one 3-frame snippet, SC-SfMLearner's train step at one scale.

    With target t = frame 1 and references r in (0, 2):

    * photometric = sum_r [pair(t <- r, D_t, pose t->r)[0] + pair(r <- t, D_r, pose r->t)[0]]
      (4 terms, summed, not averaged);
    * geometry = the same 4-term sum of the geometry losses;
    * smoothness = sum over the 3 frames f of edge_aware_smoothness(1 / D_f, img_f);
    * total = w_photo photometric + w_smooth smoothness + w_geometry geometry.

    Args:
        imgs: (B, 3, 3, H, W) = [ref0, target, ref2] RGB.
        depths: (B, 3, 1, H, W) depths of the same frames (> 0).
        poses: target -> ref vectors, (B, 2, 6) or [(B, 6) to ref0, (B, 6) to ref2];
            or a dict with keys 'tgt_to_ref0', 'tgt_to_ref2', 'ref0_to_tgt', 'ref2_to_tgt'.
        K: (B, 3, 3).
        poses_inv: ref -> target vectors in the same layout (unless ``poses`` is a dict).
        weights: (photo, smooth, geometry), default (1.0, 0.1, 0.5).
        options: :func:`pair_loss`'s keywords (:class:`orbsfm.models.loss_options.LossOptions`).

    Returns:
        dict of scalars: total, photometric, smoothness, geometry.
    """
    check_shape("imgs", imgs, "(B, 3, 3, H, W)", 5, {1: 3, 2: 3})
    b, _, _, h, w = imgs.shape
    check_shape("depths", depths, f"(B, 3, 1, {h}, {w}) with B = {b}", 5, {0: b, 1: 3, 2: 1, 3: h, 4: w})
    if len(weights) != 3:
        raise InvalidValueError(f"weights must be (photo, smooth, geometry), got {weights!r}")
    fwd, inv = _poses(poses, poses_inv)
    return frame_pairs_loss(imgs, depths, {(1, 0): (fwd[0], inv[0]), (1, 2): (fwd[1], inv[1])}, K, weights,
                            **options)


def frame_pairs_loss(
    imgs: torch.Tensor,
    depths: torch.Tensor,
    pair_poses: Mapping[tuple[int, int], tuple[torch.Tensor, torch.Tensor]],
    K: torch.Tensor,
    weights: tuple[float, float, float] = (PHOTO_WEIGHT, SMOOTH_WEIGHT, GEOMETRY_WEIGHT),
    **options: Any,
) -> dict[str, torch.Tensor]:
    """The loss of a snippet over any scheme of frame pairs: training's and SOA's one loss.

    * photometric = sum over pairs (a, j) of pair(a <- j, D_a, pose a->j)[0] +
      pair(j <- a, D_j, pose j->a)[0] (summed, not averaged); geometry alike;
    * smoothness = sum over the L frames f of edge_aware_smoothness(1 / D_f, img_f)
      (of D_f with ``smooth="depth"``, as released);
    * total = w_photo photometric + w_smooth smoothness + w_geometry geometry.

    Training pairs the middle frame with each neighbour, ``{(1, 0), (1, 2)}``
    (:func:`snippet_loss`); SOA pairs frame 0 with every later one or each
    frame with the next (:func:`orbsfm.adapt.soa.snippet_losses`).

    Args:
        imgs: (B, L, 3, H, W) the frames the loss compares; depths: (B, L, 1, H, W) (> 0); K: (B, 3, 3).
        pair_poses: {(a, j): (pose a -> j (B, 6), pose j -> a (B, 6))}, in summation order.
        weights: (photo, smooth, geometry).
        options: :func:`pair_loss`'s keywords (:class:`orbsfm.models.loss_options.LossOptions`).

    Returns:
        dict of scalars: total, photometric, smoothness, geometry.
    """
    unknown = set(options) - set(_PAIR_OPTIONS)
    if unknown:
        raise InvalidValueError(f"unknown loss option(s) {sorted(unknown)}; allowed: {sorted(_PAIR_OPTIONS)}")
    photo = imgs.new_zeros(())
    geo = imgs.new_zeros(())
    frames: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}  # one view a frame: one gradient sum for its depth
    for (a, j), (p_fwd, p_inv) in pair_poses.items():
        (img_a, depth_a), (img_j, depth_j) = (frames.setdefault(f, (imgs[:, f], depths[:, f])) for f in (a, j))
        p1, g1 = pair_loss(img_a, img_j, depth_a, depth_j, p_fwd, K, **options)
        p2, g2 = pair_loss(img_j, img_a, depth_j, depth_a, p_inv, K, **options)
        photo = photo + p1 + p2
        geo = geo + g1 + g2
    on_depth = options.get("smooth", "disparity") == "depth"
    smooth = sum(edge_aware_smoothness(depths[:, f] if on_depth else 1.0 / depths[:, f], imgs[:, f])
                 for f in range(imgs.shape[1]))
    w_photo, w_smooth, w_geo = weights
    total = w_photo * photo + w_smooth * smooth + w_geo * geo
    return {"total": total, "photometric": photo, "smoothness": smooth, "geometry": geo}


_PAIR_OPTIONS = tuple(p for p in inspect.signature(pair_loss).parameters
                      if inspect.signature(pair_loss).parameters[p].kind is inspect.Parameter.KEYWORD_ONLY)
