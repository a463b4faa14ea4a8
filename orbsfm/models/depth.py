"""DepthNet: ResNet encoder + U-Net disparity decoder (monodepth2 / SC-SfMLearner).

Decoder (monodepth2 ``DepthDecoder``, SC-SfMLearner ``DispResNet``): channels
``[16, 32, 64, 128, 256]``; for i = 4..0: ``upconv_i_0`` (3x3 reflection-padded
conv + ELU), nearest 2x upsampling, concatenation with encoder map i-1 (none at
i = 0), ``upconv_i_1`` (3x3 reflection-padded conv + ELU); at scales 0..3 a
3x3 reflection-padded conv to 1 channel, sigmoid, ``disp = 10 * sigmoid + 0.01``.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from orbsfm.errors import InvalidValueError
from orbsfm.models.encoders import resnet_encoder

DECODER_CHANNELS = (16, 32, 64, 128, 256)
SCALES = (0, 1, 2, 3)
DISP_ALPHA = 10.0
DISP_BETA = 0.01


class Conv3x3(nn.Module):
    """3x3 conv with reflection padding: (B, C_in, H, W) -> (B, C_out, H, W)."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.pad = nn.ReflectionPad2d(1)
        self.conv = nn.Conv2d(in_channels, out_channels, kernel_size=3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(self.pad(x))


class ConvBlock(nn.Module):
    """:class:`Conv3x3` + ELU: (B, C_in, H, W) -> (B, C_out, H, W)."""

    def __init__(self, in_channels: int, out_channels: int) -> None:
        super().__init__()
        self.conv = Conv3x3(in_channels, out_channels)
        self.nonlin = nn.ELU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.nonlin(self.conv(x))


class DepthDecoder(nn.Module):
    """U-Net disparity decoder over the 5 encoder maps.

    Args:
        num_ch_enc: channels of the 5 encoder maps.
        width: multiplier of the decoder channels ``(16, 32, 64, 128, 256)``
            (at least 1 channel each).
    """

    def __init__(self, num_ch_enc: list[int], width: float = 1.0) -> None:
        super().__init__()
        if len(num_ch_enc) != 5:
            raise InvalidValueError(f"num_ch_enc must list 5 channel counts, got {num_ch_enc!r}")
        self.num_ch_enc = list(num_ch_enc)
        self.num_ch_dec = [max(1, int(c * width)) for c in DECODER_CHANNELS]
        upconv0, upconv1 = [], []
        for i in range(5):  # index i = decoder stage i (stage 4 runs first)
            c_in = self.num_ch_enc[-1] if i == 4 else self.num_ch_dec[i + 1]
            upconv0.append(ConvBlock(c_in, self.num_ch_dec[i]))
            c_in = self.num_ch_dec[i] + (self.num_ch_enc[i - 1] if i > 0 else 0)
            upconv1.append(ConvBlock(c_in, self.num_ch_dec[i]))
        self.upconv0 = nn.ModuleList(upconv0)
        self.upconv1 = nn.ModuleList(upconv1)
        self.dispconv = nn.ModuleList([Conv3x3(self.num_ch_dec[s], 1) for s in SCALES])

    def forward(self, features: list[torch.Tensor], all_scales: bool = True) -> list[torch.Tensor]:
        """Disparities from the encoder maps.

        Args:
            features: 5 maps, map k (B, num_ch_enc[k], H/2^(k+1), W/2^(k+1)).
            all_scales: False computes only scale 0.

        Returns:
            disparities in (0.01, 10.01), scale s (B, 1, H/2^s, W/2^s), full
            scale first; 4 maps, or 1 when ``all_scales`` is False.
        """
        if len(features) != 5:
            raise InvalidValueError(f"DepthDecoder expects 5 encoder maps, got {len(features)}")
        outputs: dict[int, torch.Tensor] = {}
        x = features[-1]
        for i in range(4, -1, -1):
            x = self.upconv0[i](x)
            x = F.interpolate(x, scale_factor=2, mode="nearest")
            if i > 0:
                x = torch.cat([x, features[i - 1]], dim=1)
            x = self.upconv1[i](x)
            if i in SCALES and (all_scales or i == 0):
                outputs[i] = DISP_ALPHA * torch.sigmoid(self.dispconv[i](x)) + DISP_BETA
        return [outputs[s] for s in sorted(outputs)]


class DepthNet(nn.Module):
    """Monocular disparity network: ResNet encoder on RGB + U-Net decoder.

    Args:
        depth: ResNet depth of the encoder, 50 (paper) or 18.
        pretrained_path: local torchvision ResNet state dict of that depth for
            ImageNet initialisation (see :func:`orbsfm.models.encoders.resnet_encoder`).
        width: channel multiplier of encoder (ResNet-18 only) and decoder; 1.0
            is the paper's network.
    """

    def __init__(self, depth: int = 50, pretrained_path: str | Path | None = None, width: float = 1.0) -> None:
        super().__init__()
        if depth not in (18, 50):
            raise InvalidValueError(f"DepthNet depth must be 18 or 50, got {depth!r}")
        self.encoder = resnet_encoder(depth, 3, pretrained_path, width=width)
        self.decoder = DepthDecoder(self.encoder.num_ch_enc, width=width)

    def forward(self, x: torch.Tensor, all_scales: bool = False) -> torch.Tensor | list[torch.Tensor]:
        """Disparity of an image.

        Args:
            x: normalised RGB (B, 3, H, W), H and W multiples of 32 and at least 64 (the
                decoder pads the 1/32 scale by a pixel each side, which needs 2 of them).
            all_scales: return the 4 scales instead of the full one.

        Returns:
            (B, 1, H, W) disparity in (0.01, 10.01); with ``all_scales`` a list
            of 4, scale s (B, 1, H/2^s, W/2^s), full scale first. Depth = 1 / disp.
        """
        if x.dim() != 4 or x.shape[1] != 3 or any(n % 32 or n < 64 for n in x.shape[2:]):
            raise InvalidValueError(
                f"DepthNet expects x: (B, 3, H, W) with H and W multiples of 32, at least 64, got {tuple(x.shape)}"
            )
        disps = self.decoder(self.encoder(x), all_scales=all_scales)
        return disps if all_scales else disps[0]
