"""Sparse ORB -> the paper's 33-channel tensor, on the tensor's device.

Channel 0 marks keypoint pixels, channels 1..32 hold that keypoint's 32
descriptor bytes / 255, every other pixel is 0 (paper section III-C).

Defaults fix what the released code gets wrong; each of its behaviours is a
named option so its checkpoints can be matched:

=============  =====================  ====================================
option         default                released code
=============  =====================  ====================================
flag_value     1.0                    1/255 (the whole map was divided by 255)
rounding       "round" (floor(x+0.5)) "trunc" (int(x))
collisions     "max_response"         "last" (a later keypoint overwrites)
=============  =====================  ====================================

Horizontal flip: like the released code we flip the finished map
(:func:`flip_dense`). Flipping keypoint x to W-1-x before densifying gives the
same map except for keypoints at exact half-pixel x, where rounding goes the
other way; flipping the map keeps descriptors and winners untouched.

Collisions are resolved by sorting, not by scatter order, so the result is the
same on CPU and GPU: stable sort by response, then stable sort by pixel; the
last keypoint of each pixel wins (highest response, ties to the later one).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from orbsfm.errors import InvalidValueError

if TYPE_CHECKING:
    import torch

ROUNDING = ("round", "trunc")
COLLISIONS = ("max_response", "last")
CHANNELS = 33


def densify(
    xy: "torch.Tensor",
    descriptors: "torch.Tensor",
    response: "torch.Tensor",
    count: "torch.Tensor",
    height: int,
    width: int,
    *,
    flag_value: float = 1.0,
    rounding: str = "round",
    collisions: str = "max_response",
    dtype: "torch.dtype | None" = None,
) -> "torch.Tensor":
    """Build dense ORB maps.

    Args:
        xy: (B, K, 2) float keypoint positions (x, y) in pixels.
        descriptors: (B, K, 32) uint8.
        response: (B, K) float.
        count: (B,) integer: keypoints ``0..count-1`` of each frame are valid.
        height, width: map size (the frame's stored size).

        dtype: float dtype of the map (default float32), or ``torch.uint8`` for
            the same map times 255 (flag round(255 flag_value), descriptor bytes as
            they are): exact, 4x smaller to ship from DataLoader workers; divide by
            255 on the device.

    Returns:
        (B, 33, height, width) on ``xy``'s device.
    """
    import torch

    if xy.ndim != 3 or xy.shape[-1] != 2:
        raise InvalidValueError(f"xy must be (B, K, 2), got {tuple(xy.shape)}")
    b, k, _ = xy.shape
    if descriptors.shape != (b, k, 32):
        raise InvalidValueError(f"descriptors must be (B, K, 32) = {(b, k, 32)}, got {tuple(descriptors.shape)}")
    if response.shape != (b, k) or count.shape != (b,):
        raise InvalidValueError(f"response must be (B, K) and count (B,); got {tuple(response.shape)}, {tuple(count.shape)}")
    if rounding not in ROUNDING or collisions not in COLLISIONS:
        raise InvalidValueError(f"rounding in {ROUNDING}, collisions in {COLLISIONS}; got {rounding!r}, {collisions!r}")
    device = xy.device
    dtype = dtype or torch.float32
    out = torch.zeros(b, CHANNELS, height * width, device=device, dtype=dtype)

    valid = torch.arange(k, device=device)[None, :] < count.to(device)[:, None]
    if rounding == "round":
        pix = torch.floor(xy + 0.5)
    else:
        pix = torch.trunc(xy)
    px = pix[..., 0].long().clamp_(0, width - 1)
    py = pix[..., 1].long().clamp_(0, height - 1)
    batch = torch.arange(b, device=device)[:, None].expand(b, k)
    lin = (batch * (height * width) + py * width + px)[valid]
    if lin.numel() == 0:
        return out.view(b, CHANNELS, height, width)
    order = torch.arange(lin.numel(), device=device)
    if collisions == "max_response":
        order = torch.argsort(response[valid], stable=True)
    order = order[torch.argsort(lin[order], stable=True)]
    lin_sorted = lin[order]
    last = torch.ones_like(lin_sorted, dtype=torch.bool)
    last[:-1] = lin_sorted[1:] != lin_sorted[:-1]
    winners = order[last]
    lin_w = lin[winners]
    b_w, p_w = lin_w // (height * width), lin_w % (height * width)
    values = torch.empty(len(winners), CHANNELS, device=device, dtype=dtype)
    if dtype == torch.uint8:
        values[:, 0] = round(flag_value * 255)
        values[:, 1:] = descriptors[valid][winners]
    else:
        values[:, 0] = flag_value
        values[:, 1:] = descriptors[valid][winners].to(dtype) / 255.0
    channels = torch.arange(CHANNELS, device=device)
    out[b_w[:, None], channels[None, :], p_w[:, None]] = values  # unique indices: deterministic
    return out.view(b, CHANNELS, height, width)


def densify_batch(batch: "dict[str, torch.Tensor]", device: "torch.device | str", height: int, width: int,
                  **options) -> "torch.Tensor":
    """Dense maps of a collated batch of snippets, on ``device``.

    Args:
        batch: ``orb_xy`` (B, L, K, 2), ``orb_descriptors`` (B, L, K, 32),
            ``orb_response`` (B, L, K), ``orb_count`` (B, L), as
            :class:`orbsfm.data.snippets.SnippetDataset` gives them collated.
        options: :func:`densify`'s keyword options (flag_value, rounding, collisions).

    Returns:
        (B, L, 33, height, width).
    """
    b, length = batch["orb_count"].shape[:2]
    flat = lambda key: batch[key].flatten(0, 1).to(device, non_blocking=True)
    return densify(flat("orb_xy"), flat("orb_descriptors"), flat("orb_response"), flat("orb_count"),
                   height, width, **options).view(b, length, CHANNELS, height, width)


def flip_dense(orb: "torch.Tensor") -> "torch.Tensor":
    """Horizontal flip of (B, 33, H, W) maps, as the released code flips samples."""
    return orb.flip(-1)
