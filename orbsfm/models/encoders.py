"""ResNet encoders returning the five feature maps used by the decoders.

As in monodepth2 / SC-SfMLearner (``networks/resnet_encoder.py``): a torchvision
ResNet built with ``weights=None`` (nothing is ever downloaded; narrower ones are
torchvision's layout at other widths, :class:`BasicBlock`), its first conv
widened to ``in_channels`` when several frames (or ORB maps) are stacked, and
its pooling/classifier head removed. ImageNet initialisation comes only from a
local torchvision state-dict file.

The encoder does not normalise its input: like SC-SfMLearner, feed it images
already normalised by the data pipeline (e.g. ``(x - 0.45) / 0.225``).
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from orbsfm.errors import InvalidValueError

# torchvision constructor and channels of [relu(bn1(conv1)), layer1, ..., layer4]
_RESNETS = {
    18: ("resnet18", [64, 64, 128, 256, 512]),
    34: ("resnet34", [64, 64, 128, 256, 512]),
    50: ("resnet50", [64, 256, 512, 1024, 2048]),
    101: ("resnet101", [64, 256, 512, 1024, 2048]),
    152: ("resnet152", [64, 256, 512, 1024, 2048]),
}


_BLOCKS = {18: (2, 2, 2, 2), 34: (3, 4, 6, 3)}  # BasicBlocks per layer


class SparseInputConv2d(nn.Conv2d):
    """``nn.Conv2d`` for inputs whose channels from ``dense_channels`` on are zero at most pixels.

    The ORB maps a PoseNet reads are non-zero only at keypoints (about 150 of
    8,192 pixels a frame at 128x64, 1,000 of 212,992 at 832x256), so the first
    convolution over them is computed from the keypoints alone: each keypoint's
    channel vector times the kernel taps that reach it, scatter-added into the
    output. The result is ``conv2d`` up to the order of float additions; the
    parameters, their names and initialisation are ``nn.Conv2d``'s, so state
    dicts move between the two unchanged. torch's sparse tensors have no
    strided convolution, hence this hand-written one.

    Args:
        dense_channels: leading input channels treated as dense (6 RGB channels
            before the ORB maps in the concatenate PoseNet; 0 for an ORB encoder).
        flag_channels: input channels that are non-zero wherever any channel
            after ``dense_channels`` is (the keypoint flags of ORB maps): the
            keypoints are found from these alone. None: from every channel, a
            pass over the whole input that costs as much as the rest.
        max_density: above this fraction of non-zero pixels the ordinary dense
            convolution is used.
        Other arguments as ``nn.Conv2d`` (no groups or dilation).
    """

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int, stride: int = 1, padding: int = 0,
                 bias: bool = True, dense_channels: int = 0, flag_channels: tuple[int, ...] | None = None,
                 max_density: float = 0.1) -> None:
        super().__init__(in_channels, out_channels, kernel_size, stride=stride, padding=padding, bias=bias)
        if not 0 <= dense_channels < in_channels:
            raise InvalidValueError(f"dense_channels must be in [0, {in_channels}), got {dense_channels}")
        if flag_channels is not None and not all(dense_channels <= c < in_channels for c in flag_channels):
            raise InvalidValueError(f"flag_channels must lie in [{dense_channels}, {in_channels}), got {flag_channels}")
        self.dense_channels, self.max_density = dense_channels, max_density
        self.flag_channels = None if flag_channels is None else tuple(flag_channels)

    def sparse_input(self, x: torch.Tensor) -> "KeypointMaps | torch.Tensor":
        """``x`` as :class:`KeypointMaps` for this convolution, or ``x`` itself when the
        dense convolution is the one to use (wrong shape, or above ``max_density``)."""
        if x.dim() != 4 or x.shape[1] != self.in_channels:
            return x
        d = self.dense_channels
        flags = x[:, d:] if self.flag_channels is None else x[:, list(self.flag_channels)]
        hit = flags.ne(0).any(1)  # (B, H, W): pixels with a keypoint
        if hit.sum().item() > self.max_density * hit.numel():
            return x
        bi, yi, xi = hit.nonzero(as_tuple=True)
        return KeypointMaps(x[:, :d] if d else None, tuple(x.shape), bi, yi, xi, x[bi, d:, yi, xi])

    def forward(self, x: "torch.Tensor | KeypointMaps") -> torch.Tensor:
        """``conv2d(x)``.

        Args:
            x: (B, in_channels, H, W), or the same maps as :class:`KeypointMaps`
                (from :meth:`sparse_input`, or their variants).

        Returns:
            (B, out_channels, Ho, Wo), as ``nn.Conv2d`` gives.
        """
        if not isinstance(x, KeypointMaps):
            x = self.sparse_input(x)
            if not isinstance(x, KeypointMaps):
                return super().forward(x)  # dense, or nn.Conv2d's own error
        if x.shape[1] != self.in_channels or (x.dense is None) != (self.dense_channels == 0):
            raise InvalidValueError(f"{type(self).__name__} expects maps of {self.in_channels} channels, "
                                    f"{self.dense_channels} of them dense, got {x.shape} with "
                                    f"{0 if x.dense is None else x.dense.shape[1]} dense")
        d = self.dense_channels
        (kh, kw), (sh, sw), (ph, pw) = self.kernel_size, self.stride, self.padding
        b, _, h, w = x.shape
        ho, wo = (h + 2 * ph - kh) // sh + 1, (w + 2 * pw - kw) // sw + 1
        bi, yi, xi, feats = x.bi, x.yi, x.xi, x.feats  # (N,) each and (N, C_tail)
        rows = torch.zeros(b * ho * wo + 1, self.out_channels, dtype=feats.dtype, device=feats.device)  # + a sink row
        weight = self.weight[:, d:]
        # tap dy reaches output row (y + ph - dy) / sh when that is whole: split the keypoints by
        # (y + ph) mod sh and (x + pw) mod sw, each class meeting its own subset of taps
        for ry in range(sh):
            for rx in range(sw):
                sel = ((yi + ph) % sh == ry) & ((xi + pw) % sw == rx)
                if not sel.any():
                    continue
                dys, dxs = torch.arange(ry, kh, sh, device=feats.device), torch.arange(rx, kw, sw, device=feats.device)
                taps = weight[:, :, ry::sh, rx::sw]  # (O, C_tail, ny, nx)
                contrib = feats[sel] @ taps.permute(1, 2, 3, 0).reshape(taps.shape[1], -1)  # (n, ny * nx * O)
                oy = (yi[sel, None] + ph - dys) // sh  # (n, ny)
                ox = (xi[sel, None] + pw - dxs) // sw  # (n, nx)
                inside = ((oy >= 0) & (oy < ho))[:, :, None] & ((ox >= 0) & (ox < wo))[:, None, :]
                index = (bi[sel, None, None] * ho + oy[:, :, None]) * wo + ox[:, None, :]
                index = torch.where(inside, index, b * ho * wo)  # taps that fall outside go to the sink
                rows.index_add_(0, index.reshape(-1), contrib.reshape(-1, self.out_channels).to(rows.dtype))
        out = rows[:-1].reshape(b, ho, wo, self.out_channels).permute(0, 3, 1, 2)
        if d:
            out = out + F.conv2d(x.dense, self.weight[:, :d], None, self.stride, self.padding)
        if self.bias is not None:
            out = out + self.bias[:, None, None]
        return out


class KeypointMaps:
    """Maps of ``shape`` (B, C, H, W) held as their first ``d`` channels dense and the
    rest at the keypoints only: the input :class:`SparseInputConv2d` reads.

    Built by :meth:`SparseInputConv2d.sparse_input`; :meth:`variants` gives the
    channel-swapped and mirrored maps a symmetric PoseNet reads without writing
    them densely (at 128x64 the dense variants of a batch's ORB pairs are 35 MB,
    for some 300 keypoints a pair). The keypoints are kept in the order of
    ``nonzero`` on the dense maps (batch, row, column), so a convolution over the
    variants equals the one over their dense form to the last bit.

    Attributes:
        dense: (B, d, H, W) or None (d = 0).
        shape: (B, C, H, W) of the whole maps.
        bi, yi, xi: (N,) batch, row and column of each keypoint.
        feats: (N, C - d) the channels after ``d`` at each keypoint.
    """

    def __init__(self, dense: torch.Tensor | None, shape: tuple[int, ...], bi: torch.Tensor, yi: torch.Tensor,
                 xi: torch.Tensor, feats: torch.Tensor) -> None:
        self.dense, self.shape = dense, torch.Size(shape)
        self.bi, self.yi, self.xi, self.feats = bi, yi, xi, feats

    def dim(self) -> int:
        return len(self.shape)

    def variants(self, swap: torch.Tensor | None, mirror: bool) -> "KeypointMaps":
        """``[x, x[:, swap], flip(x), flip(x[:, swap])]`` along the batch, the parts asked for
        (as :func:`orbsfm.models.pose._variants` stacks dense maps).

        Args:
            swap: (C,) channel order; it must keep the dense channels among themselves.
            mirror: also the maps mirrored left-right.
        """
        b, c, h, w = self.shape
        d = 0 if self.dense is None else self.dense.shape[1]
        dense, feats = [self.dense], [self.feats]
        if swap is not None:
            if not bool((swap[:d] < d).all()):
                raise InvalidValueError("the channel swap must keep the dense channels among themselves")
            dense.append(None if self.dense is None else self.dense[:, swap[:d]])
            feats.append(self.feats[:, swap[d:] - d])
        k = len(feats) * (1 + mirror)
        bi = torch.cat([self.bi + i * b for i in range(len(feats))])
        yi, xi = self.yi.repeat(len(feats)), self.xi.repeat(len(feats))
        feats = torch.cat(feats)
        if mirror:  # the mirrored keypoints in the order nonzero finds them: by (batch, row, mirrored column)
            order = torch.argsort((bi * h + yi) * w + (w - 1 - xi))
            bi = torch.cat([bi, bi[order] + len(dense) * b])
            yi, xi = torch.cat([yi, yi[order]]), torch.cat([xi, w - 1 - xi[order]])
            feats = torch.cat([feats, feats[order]])
        out_dense = None
        if self.dense is not None:
            out_dense = torch.cat(dense)
            if mirror:
                out_dense = torch.cat([out_dense, out_dense.flip(-1)])
        return KeypointMaps(out_dense, (k * b, c, h, w), bi, yi, xi, feats)


class BasicBlock(nn.Module):
    """ResNet's basic residual block (He et al., 2016) in torchvision's layout.

    ``relu(bn2(conv2(relu(bn1(conv1(x))))) + shortcut(x))``, both convolutions
    3x3 without bias, ``conv1`` with the block's stride; the shortcut is
    ``downsample`` (a 1x1 conv and BatchNorm) or the input itself. Submodule
    names and creation order are torchvision's, so a state dict loads into
    either and a seeded initialisation gives the same weights (tested).
    Written here because importing torchvision costs each process seconds (it
    loads ``torch._dynamo``): an inference job at the synthetic default's size
    took 9.2 s with it and 4.8 s without (docs/BENCHMARKS.md, "Workflow
    wall-clock"); the full-width encoders still come from torchvision.

    Args:
        inplanes, planes: input and output channels.
        stride: of ``conv1`` (and of ``downsample``, which the caller builds).
        downsample: the shortcut's module, or None for the identity.
    """

    def __init__(self, inplanes: int, planes: int, stride: int = 1, downsample: nn.Module | None = None) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, kernel_size=3, stride=stride, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(planes, planes, kernel_size=3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.downsample = downsample
        self.stride = stride

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, inplanes, H, W) -> (B, planes, H / stride, W / stride)."""
        out = self.bn2(self.conv2(self.relu(self.bn1(self.conv1(x)))))
        out += x if self.downsample is None else self.downsample(x)
        return self.relu(out)


def _narrow_resnet(blocks: tuple[int, ...], base: int) -> nn.Module:
    """torchvision's BasicBlock ResNet with ``base`` channels in place of 64.

    torchvision's ``ResNet`` fixes 64 channels, so the stack is assembled here
    from :class:`BasicBlock` with torchvision's module names, creation order and
    initialisation.
    """
    net = nn.Module()
    net.conv1 = nn.Conv2d(3, base, kernel_size=7, stride=2, padding=3, bias=False)
    net.bn1 = nn.BatchNorm2d(base)
    net.relu = nn.ReLU(inplace=True)
    net.maxpool = nn.MaxPool2d(kernel_size=3, stride=2, padding=1)
    inplanes = base
    for i, n in enumerate(blocks):
        planes, stride = base * 2**i, 1 if i == 0 else 2
        down = None
        if stride != 1 or inplanes != planes:
            down = nn.Sequential(nn.Conv2d(inplanes, planes, kernel_size=1, stride=stride, bias=False),
                                 nn.BatchNorm2d(planes))
        layer = [BasicBlock(inplanes, planes, stride, down)] + [BasicBlock(planes, planes) for _ in range(n - 1)]
        setattr(net, f"layer{i + 1}", nn.Sequential(*layer))
        inplanes = planes
    for m in net.modules():  # torchvision ResNet.__init__'s initialisation
        if isinstance(m, nn.Conv2d):
            nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
        elif isinstance(m, nn.BatchNorm2d):
            nn.init.constant_(m.weight, 1)
            nn.init.constant_(m.bias, 0)
    return net


class ResNetEncoder(nn.Module):
    """A torchvision ResNet without ``avgpool``/``fc``, returning 5 feature maps.

    Submodules keep torchvision's names (``conv1``, ``bn1``, ``layer1`` ...), so
    a torchvision state dict (minus ``fc.*``) loads directly.

    Args:
        depth: 18, 34, 50, 101 or 152.
        in_channels: channels of the input (3 per stacked RGB frame).
        width: channel multiplier of the ResNet-18/34 BasicBlock stack; 1.0 is
            torchvision's network, 0.25 gives channels 16-128 (the synthetic
            default's, a quarter of the cost per pixel squared).
        sparse_from: input channels from this one on are mostly zero (ORB
            maps): the first conv is a :class:`SparseInputConv2d`. None: dense.
        flag_channels: with ``sparse_from``, the channels that flag the
            non-zero pixels (see :class:`SparseInputConv2d`).

    Attributes:
        num_ch_enc: channels of the 5 outputs, ``[64, 64, 128, 256, 512]`` for
            ResNet-18/34, ``[64, 256, 512, 1024, 2048]`` for ResNet-50/101/152,
            times ``width``.
    """

    def __init__(self, depth: int, in_channels: int, width: float = 1.0, sparse_from: int | None = None,
                 flag_channels: tuple[int, ...] | None = None) -> None:
        super().__init__()
        if depth not in _RESNETS:
            raise InvalidValueError(f"ResNet depth must be one of {sorted(_RESNETS)}, got {depth!r}")
        if not isinstance(in_channels, int) or in_channels < 1:
            raise InvalidValueError(f"in_channels must be a positive int, got {in_channels!r}")
        if width != 1.0 and (depth not in (18, 34) or not 0 < width <= 1 or round(64 * width) != 64 * width):
            raise InvalidValueError(f"width must be in (0, 1] with 64 * width whole, and only for ResNet-18/34; "
                             f"got width {width!r} for ResNet-{depth}")
        name, num_ch_enc = _RESNETS[depth]
        base = int(64 * width)
        if width == 1.0:
            import torchvision  # the full-width networks only: its import costs a process seconds

            net = getattr(torchvision.models, name)(weights=None)
        else:
            net = _narrow_resnet(_BLOCKS[depth], base)
        if sparse_from is not None:
            conv1 = SparseInputConv2d(in_channels, base, kernel_size=7, stride=2, padding=3, bias=False,
                                      dense_channels=sparse_from, flag_channels=flag_channels)
            nn.init.kaiming_normal_(conv1.weight, mode="fan_out", nonlinearity="relu")  # torchvision's init
            net.conv1 = conv1
        elif in_channels != 3:
            conv1 = nn.Conv2d(in_channels, base, kernel_size=7, stride=2, padding=3, bias=False)
            nn.init.kaiming_normal_(conv1.weight, mode="fan_out", nonlinearity="relu")  # torchvision's init
            net.conv1 = conv1
        self.depth = depth
        self.in_channels = in_channels
        self.width = width
        self.num_ch_enc = [int(c * width) for c in num_ch_enc]
        self.conv1 = net.conv1
        self.bn1 = net.bn1
        self.relu = net.relu
        self.maxpool = net.maxpool
        self.layer1 = net.layer1
        self.layer2 = net.layer2
        self.layer3 = net.layer3
        self.layer4 = net.layer4

    def forward(self, x: "torch.Tensor | KeypointMaps") -> list[torch.Tensor]:
        """Feature pyramid of ``x``.

        Args:
            x: (B, in_channels, H, W), or :class:`KeypointMaps` of that shape for a
                ``sparse_from`` encoder.

        Returns:
            5 maps: relu(bn1(conv1(x))) (B, 64, H/2, W/2), layer1 (B, c1, H/4, W/4),
            layer2 (B, c2, H/8, W/8), layer3 (B, c3, H/16, W/16),
            layer4 (B, c4, H/32, W/32), channels ``num_ch_enc`` (sizes rounded up).
        """
        if x.dim() != 4 or x.shape[1] != self.in_channels:
            raise InvalidValueError(
                f"ResNet-{self.depth} encoder expects x: (B, {self.in_channels}, H, W), got {tuple(x.shape)}"
            )
        f0 = self.relu(self.bn1(self.conv1(x)))
        f1 = self.layer1(self.maxpool(f0))
        f2 = self.layer2(f1)
        f3 = self.layer3(f2)
        f4 = self.layer4(f3)
        return [f0, f1, f2, f3, f4]


def tile_first_conv(weight: torch.Tensor, in_channels: int) -> torch.Tensor:
    """Widen RGB conv filters to ``in_channels`` as monodepth2 does for stacked frames.

    The 3 RGB filters are repeated along the input-channel axis (cut to
    ``in_channels`` when it is not a multiple of 3) and divided by
    ``in_channels / 3`` so the response to identical stacked frames is unchanged.

    Args:
        weight: (C_out, 3, k, k) ImageNet filters.
        in_channels: number of input channels wanted.

    Returns:
        (C_out, in_channels, k, k).
    """
    if weight.dim() != 4 or weight.shape[1] != 3:
        raise InvalidValueError(f"first-conv weight must be (C_out, 3, k, k), got {tuple(weight.shape)}")
    reps = math.ceil(in_channels / 3)
    tiled = torch.cat([weight] * reps, dim=1)[:, :in_channels]
    return tiled / (in_channels / 3)


def load_imagenet(encoder: ResNetEncoder, path: str | Path) -> None:
    """Initialise ``encoder`` in place from a local torchvision ResNet state dict.

    ``fc.*`` entries are ignored; missing ``num_batches_tracked`` buffers are
    tolerated (older torchvision files lack them); ``conv1.weight`` is tiled by
    :func:`tile_first_conv` when ``encoder.in_channels != 3``. Any other missing
    key or shape mismatch raises ``ValueError`` naming the file.
    """
    path = Path(path)
    loaded = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(loaded, dict):
        raise InvalidValueError(f"{path}: expected a torchvision state dict, got {type(loaded).__name__}")
    state = encoder.state_dict()
    missing = [k for k in state if k not in loaded and not k.endswith("num_batches_tracked")]
    if missing:
        raise InvalidValueError(
            f"{path}: not a ResNet-{encoder.depth} state dict, missing {len(missing)} keys, e.g. {missing[:3]}"
        )
    for key in state:
        if key not in loaded:
            continue
        value = loaded[key]
        if key == "conv1.weight" and encoder.in_channels != 3:
            value = tile_first_conv(value, encoder.in_channels)
        if value.shape != state[key].shape:
            raise InvalidValueError(
                f"{path}: {key} has shape {tuple(value.shape)}, ResNet-{encoder.depth} needs {tuple(state[key].shape)}"
            )
        state[key] = value
    encoder.load_state_dict(state)


def resnet_encoder(depth: int, in_channels: int, pretrained_path: str | Path | None = None,
                   width: float = 1.0, sparse_from: int | None = None,
                   flag_channels: tuple[int, ...] | None = None) -> ResNetEncoder:
    """A :class:`ResNetEncoder`, optionally ImageNet-initialised from a local file.

    Args:
        depth: 18 or 50 (34, 101, 152 also work).
        in_channels: input channels; 3 per stacked RGB frame.
        pretrained_path: a torchvision ResNet state dict of the same depth
            (``torch.save(resnetXX(weights=...).state_dict(), path)``), read with
            ``torch.load(path, weights_only=True)``; None keeps torchvision's
            random initialisation.

        width: channel multiplier (see :class:`ResNetEncoder`); ImageNet
            weights exist only for 1.0.
        sparse_from, flag_channels: see :class:`ResNetEncoder`.

    Returns:
        the encoder; ``forward(x: (B, in_channels, H, W))`` returns 5 maps.
    """
    if pretrained_path is not None and width != 1.0:
        raise InvalidValueError(f"ImageNet weights fit width 1.0 only, got width {width} with {pretrained_path}")
    encoder = ResNetEncoder(depth, in_channels, width, sparse_from, flag_channels)
    if pretrained_path is not None:
        load_imagenet(encoder, pretrained_path)
    return encoder
