"""Colour jitter of a batch of training snippets (the networks' inputs only), and still pairs.

torchvision's functional colour ops do the jitter's pixel work; the draws, and the still
pairs' noise and gain, come from a generator the trainer seeds by (seed, iteration), so a
resumed run augments as an unbroken one.
"""

from __future__ import annotations

import torch

from orbsfm.models.geometry import check_shape
from orbsfm.train.options import JitterOptions, StillOptions


def jitter_snippets(rgb: torch.Tensor, options: JitterOptions, generator: torch.Generator) -> torch.Tensor:
    """Each snippet's frames, with probability ``options.p``, all under one colour change.

    Args:
        rgb: (B, L, 3, H, W) in [0, 1].
        options: the factors' ranges (:class:`~orbsfm.train.options.JitterOptions`).
        generator: the CPU generator the draws come from (5 uniforms a snippet, drawn
            whether or not it is jittered, so one snippet's draw never shifts another's).

    Returns:
        (B, L, 3, H, W) in [0, 1]; ``rgb`` itself when no snippet is jittered.
    """
    from torchvision.transforms.v2 import functional as F

    check_shape("rgb", rgb, "(B, L, 3, H, W)", 5, {2: 3})
    draws = torch.rand(rgb.shape[0], 5, generator=generator, dtype=torch.float64)
    picked = [i for i in range(rgb.shape[0]) if draws[i, 0] < options.p]
    if not picked:
        return rgb
    out = rgb.clone()
    for i in picked:
        u = 2 * draws[i, 1:] - 1  # uniform in [-1, 1)
        x = F.adjust_brightness(out[i], 1 + options.brightness * float(u[0]))
        x = F.adjust_contrast(x, 1 + options.contrast * float(u[1]))
        x = F.adjust_saturation(x, 1 + options.saturation * float(u[2]))
        out[i] = F.adjust_hue(x, options.hue * float(u[3])) if options.hue else x
    return out


def still_pairs(frames: torch.Tensor, options: StillOptions, generator: torch.Generator
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """Two views of each frame that differ by sensor noise and gain alone (no motion).

    Args:
        frames: (B, 3, H, W) in [0, 1].
        options: the noise and gain (:class:`~orbsfm.train.options.StillOptions`).
        generator: the CPU generator the noise comes from.

    Returns:
        two (B, 3, H, W) in [0, 1].
    """
    check_shape("frames", frames, "(B, 3, H, W)", 4, {1: 3})
    b = frames.shape[0]
    views = []
    for _ in range(2):
        gain = torch.exp(options.gain * torch.randn(b, 1, 1, 1, generator=generator))
        noise = options.noise / 255 * torch.randn(frames.shape, generator=generator)
        views.append((frames * gain.to(frames) + noise.to(frames)).clamp(0, 1))
    return views[0], views[1]
