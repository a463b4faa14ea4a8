"""Pose networks of ORB-SfMLearner: a shared decoder and three encoders.

Inputs, for a target frame t and a source frame s (all normalised, same H, W):

* ``rgb_pair``: (B, 6, H, W) = ``[rgb_t (3), rgb_s (3)]``.
* ``orb_pair``: (B, 66, H, W) = ``[orb_t (33), orb_s (33)]``, each the
  33-channel map of :mod:`orbsfm.orb.dense` (keypoint flag, 32 descriptor bytes).

Every network returns (B, 6) = ``[tx, ty, tz, rx, ry, rz]``, translation then
rotation parameters of the motion between the two frames; which frame maps to
which and the rotation parametrisation (SC-SfMLearner: Euler angles) are fixed
by the geometry that turns the vector into a matrix, not here. All share the
call signature ``net(rgb_pair, orb_pair)``; the baseline ignores ``orb_pair``.

* :class:`PoseNetBaseline`: ResNet-18 on ``rgb_pair`` (SC-SfMLearner).
* :class:`PoseNetConcat`: ResNet-18 on the 72 channels
  ``[rgb_t (3), rgb_s (3), orb_t (33), orb_s (33)]`` = ``cat([rgb_pair, orb_pair], 1)``.
* :class:`PoseNetAttention`: ResNet-18 on ``rgb_pair`` and ResNet-18 on
  ``orb_pair``, cross-attention with queries from ORB and keys/values from RGB
  on the layer-4 maps, decoder on [RGB layer-4, attention output].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import torch
from torch import nn

from orbsfm.errors import InvalidValueError
from orbsfm.models.encoders import KeypointMaps, resnet_encoder

RGB_CHANNELS = 3
ORB_CHANNELS = 33
POSE_SCALE = 0.01


class PoseDecoder(nn.Module):
    """SC-SfMLearner's pose decoder over one or more layer-4 maps.

    Per input a 1x1 conv ``in_channels -> 256`` + ReLU (one conv per input, or
    with ``shared_squeeze`` one conv for all, as the released attention PoseNet;
    with one input this is monodepth2's ``squeeze``), concatenation, then
    3x3 conv ``256 * num_inputs -> 256`` + ReLU, 3x3 conv ``256 -> 256`` + ReLU,
    1x1 conv ``256 -> 6``, spatial mean, times 0.01.

    Args:
        num_inputs: number of feature maps the forward takes.
        in_channels: channels of each map (512 for ResNet-18).
        hidden: channels of the hidden convs (256 in SC-SfMLearner).
        scale: (translation, rotation) factors on the output, 0.01 both in
            SC-SfMLearner. A larger rotation factor makes a turn as cheap to
            express at initialisation as the sideways step it resembles.
        shared_squeeze: one squeeze conv serves every input (``squeeze`` holds one
            module), so a training step updates it once from all inputs' gradients.
    """

    def __init__(self, num_inputs: int = 1, in_channels: int = 512, hidden: int = 256,
                 scale: tuple[float, float] = (POSE_SCALE, POSE_SCALE), shared_squeeze: bool = False) -> None:
        super().__init__()
        if num_inputs < 1:
            raise InvalidValueError(f"num_inputs must be >= 1, got {num_inputs}")
        self.num_inputs = num_inputs
        self.in_channels = in_channels
        # the factors as Python floats, made a tensor of the output's dtype at each call: a float32
        # buffer turned float64 would carry float32's 0.01 (2e-8 off) into a double-precision run
        self.scale = (float(scale[0]),) * 3 + (float(scale[1]),) * 3
        self.shared_squeeze = shared_squeeze
        self.squeeze = nn.ModuleList([nn.Conv2d(in_channels, hidden, kernel_size=1)
                                      for _ in range(1 if shared_squeeze else num_inputs)])
        self.pose0 = nn.Conv2d(hidden * num_inputs, hidden, kernel_size=3, padding=1)
        self.pose1 = nn.Conv2d(hidden, hidden, kernel_size=3, padding=1)
        self.pose2 = nn.Conv2d(hidden, 6, kernel_size=1)
        self.relu = nn.ReLU()

    def forward(self, features: Sequence[torch.Tensor]) -> torch.Tensor:
        """Pose from feature maps.

        Args:
            features: ``num_inputs`` maps, each (B, in_channels, h, w), same shape.

        Returns:
            (B, 6) = ``scale`` * spatial mean of the last conv: [tx, ty, tz, rx, ry, rz].
        """
        if len(features) != self.num_inputs:
            raise InvalidValueError(f"PoseDecoder expects {self.num_inputs} feature maps, got {len(features)}")
        first = features[0]
        for f in features:
            if f.dim() != 4 or f.shape[1] != self.in_channels or f.shape != first.shape:
                raise InvalidValueError(
                    f"PoseDecoder expects {self.num_inputs} maps of shape (B, {self.in_channels}, h, w), "
                    f"all equal, got {[tuple(g.shape) for g in features]}"
                )
        convs = [self.squeeze[0]] * self.num_inputs if self.shared_squeeze else self.squeeze
        x = torch.cat([self.relu(conv(f)) for conv, f in zip(convs, features)], dim=1)
        x = self.relu(self.pose0(x))
        x = self.relu(self.pose1(x))
        x = self.pose2(x)
        return x.new_tensor(self.scale) * x.mean(dim=(2, 3))


def _check_pair(name: str, x: torch.Tensor, channels: int, what: str) -> None:
    if x.dim() != 4 or x.shape[1] != channels:
        raise InvalidValueError(f"{name} expects {what}: (B, {channels}, H, W), got {tuple(x.shape)}")


def _check_same_size(name: str, rgb_pair: torch.Tensor, orb_pair: torch.Tensor) -> None:
    if rgb_pair.shape[0] != orb_pair.shape[0] or rgb_pair.shape[2:] != orb_pair.shape[2:]:
        raise InvalidValueError(
            f"{name} expects rgb_pair (B, 6, H, W) and orb_pair (B, 66, H, W) with the same B, H, W, "
            f"got {tuple(rgb_pair.shape)} and {tuple(orb_pair.shape)}"
        )


def _variants(x: torch.Tensor | KeypointMaps, swap: torch.Tensor | None, mirror: bool
              ) -> torch.Tensor | KeypointMaps:
    """``x`` and the variants a symmetric PoseNet reads, stacked along the batch.

    Args:
        x: (B, C, H, W) pairs, dense or as :class:`KeypointMaps` (whose variants are
            built at the keypoints alone: :meth:`KeypointMaps.variants`).
        swap: (C,) channel order that exchanges the pair's two frames, or None.
        mirror: also every pair mirrored left-right.

    Returns:
        (kB, C, H, W), k = 1, 2 or 4: ``[x, x[:, swap], flip(x), flip(x[:, swap])]``
        without the parts not asked for. Each variant is written once into one
        tensor: half the time of concatenating them (the ORB maps make these copies
        a tenth of a training step).
    """
    b, k = x.shape[0], (1 + (swap is not None)) * (1 + mirror)
    if k == 1:
        return x
    if isinstance(x, KeypointMaps):
        return x.variants(swap, mirror)
    out = x.new_empty((k * b, *x.shape[1:]))
    out[:b] = x
    if swap is not None:
        out[b:2 * b] = x[:, swap]
    if mirror:
        half = k * b // 2
        out[half:] = out[:half].flip(-1)
    return out


def _swap_index(*groups: int, device: torch.device | None = None) -> torch.Tensor:
    """Channel order exchanging the two frames of each group of ``2 c`` channels: [t (c), s (c)] -> [s, t]."""
    index, start = [], 0
    for size in groups:
        half = size // 2
        index += [start + half + i for i in range(half)] + [start + i for i in range(half)]
        start += size
    return torch.tensor(index, device=device)


# sign of [tx, ty, tz, rx, ry, rz] under a left-right mirror M = diag(-1, 1, 1) of
# the camera: M t, and M R M = Rx(rx) Ry(-ry) Rz(-rz) for R = Rx(rx) Ry(ry) Rz(rz)
MIRROR_SIGNS = (-1.0, 1.0, 1.0, 1.0, -1.0, -1.0)


class _PoseNet(nn.Module):
    """What the three PoseNets share: ``antisymmetric`` makes a network's
    output for (s, t) exactly minus its output for (t, s); ``mirror`` makes
    the output for mirrored frames exactly the mirrored motion.

    With ``antisymmetric``, ``pose(t, s) = (g(t, s) - g(s, t)) / 2`` for the
    network g: two identical frames give exactly no motion, and a bias that
    the frames' appearance alone would add (the same for both orders) cancels.
    The negated vector is the inverse motion up to the rotation of t by R
    (degrees per frame). Training may ramp ``swap_weight`` (lambda) from 0
    to 1, ``pose = (g(t, s) - lambda g(s, t)) / (1 + lambda)``: at 0 the
    network is the plain one (a mean forward motion it can hold regardless
    of the frames bootstraps depth); at 1, as every later stage sees it, it
    must read the motion from the frames.

    With ``mirror``, ``pose = (g(x) + S g(mirror(x))) / 2`` with ``S`` =
    :data:`MIRROR_SIGNS`: a left turn and a right turn are one thing learned
    twice, and a sideways or turning bias the network may hold cancels. The
    mirror is about the image centre, not the principal point (half a pixel
    apart at 128x64 here).
    """

    antisymmetric = False
    mirror = False
    swap_weight = 1.0  # lambda in (g(t, s) - lambda g(s, t)) / (1 + lambda); training may ramp it up to 1

    def __init__(self, pretrained_path: str | Path | None = None, width: float = 1.0,
                 scale: tuple[float, float] = (POSE_SCALE, POSE_SCALE), antisymmetric: bool = False,
                 mirror: bool = False, shared_squeeze: bool = False) -> None:
        super().__init__()
        self.antisymmetric, self.mirror = antisymmetric, mirror
        self.shared_squeeze = shared_squeeze  # read by the two-input decoder (attention) only
        self._build(pretrained_path, width, tuple(scale))

    def _build(self, pretrained_path: str | Path | None, width: float, scale: tuple[float, float]) -> None:
        """Create the encoders and decoder (the arguments as :func:`make_posenet`'s)."""
        raise NotImplementedError

    def _inputs(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor | None
                ) -> list[tuple[torch.Tensor, tuple[int, ...]]]:
        """The tensors :meth:`_pose` reads, each with its groups of ``2 c`` channels ([t (c), s (c)])."""
        raise NotImplementedError

    def _pose(self, *inputs: torch.Tensor) -> torch.Tensor:
        """(N, 6) from the tensors of :meth:`_inputs` (or their variants), N pairs."""
        raise NotImplementedError

    def forward_and_reverse(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor | None
                            ) -> tuple[torch.Tensor, torch.Tensor]:
        """(pose(t, s), pose(s, t)) of an antisymmetric network from one pass over both orders.

        Args:
            rgb_pair: (B, 6, H, W) = [rgb_t, rgb_s]; orb_pair: (B, 66, H, W) or None.

        Returns:
            two (B, 6), equal to ``self(rgb_pair, orb_pair)`` and to ``self`` on the swapped pair.
        """
        if not self.antisymmetric:
            raise InvalidValueError("forward_and_reverse needs an antisymmetric PoseNet")
        lam = self.swap_weight
        g_ts, g_st = self._symmetric(rgb_pair, orb_pair, swap=True).chunk(2)
        return (g_ts - lam * g_st) / (1 + lam), (g_st - lam * g_ts) / (1 + lam)

    def _symmetric(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor | None, swap: bool) -> torch.Tensor:
        """g on the pairs (and, with ``swap``, on the swapped pairs after them: (2B, 6)); with
        ``mirror`` each is (g(x) + S g(mirror(x))) / 2. The order-blind core."""
        inputs = [_variants(x, _swap_index(*groups, device=rgb_pair.device) if swap else None, self.mirror)
                  for x, groups in self._inputs(rgb_pair, orb_pair)]
        g = self._pose(*inputs)
        if not self.mirror:
            return g
        plain, mirrored = g.chunk(2)
        return (plain + mirrored * plain.new_tensor(MIRROR_SIGNS)) / 2

    def _output(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor | None) -> torch.Tensor:
        if self.antisymmetric:
            return self.forward_and_reverse(rgb_pair, orb_pair)[0]
        return self._symmetric(rgb_pair, orb_pair, swap=False)


class PoseNetBaseline(_PoseNet):
    """SC-SfMLearner's PoseResNet: ResNet-18 on two stacked RGB frames.

    Args:
        pretrained_path: local torchvision ResNet-18 state dict; conv1 is tiled
            to 6 channels and halved.
        width: channel multiplier of encoder and decoder (1.0: the paper's).
    """

    uses_orb = False

    def _build(self, pretrained_path: str | Path | None, width: float, scale: tuple[float, float]) -> None:
        self.encoder = resnet_encoder(18, 2 * RGB_CHANNELS, pretrained_path, width=width)
        self.decoder = PoseDecoder(num_inputs=1, in_channels=self.encoder.num_ch_enc[-1], hidden=int(256 * width),
                                   scale=scale)

    def forward(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor | None = None) -> torch.Tensor:
        """Relative pose of the pair.

        Args:
            rgb_pair: (B, 6, H, W) = [rgb_t, rgb_s].
            orb_pair: ignored (accepted so all pose networks share a signature).

        Returns:
            (B, 6) = [tx, ty, tz, rx, ry, rz].
        """
        _check_pair("PoseNetBaseline", rgb_pair, 2 * RGB_CHANNELS, "rgb_pair")
        return self._output(rgb_pair, None)

    def _inputs(self, rgb_pair, orb_pair):
        return [(rgb_pair, (2 * RGB_CHANNELS,))]

    def _pose(self, rgb_pair: torch.Tensor) -> torch.Tensor:
        return self.decoder([self.encoder(rgb_pair)[-1]])


class PoseNetConcat(_PoseNet):
    """ResNet-18 on RGB and ORB of both frames stacked as 72 input channels.

    Channel order: ``[rgb_t (3), rgb_s (3), orb_t (33), orb_s (33)]``.

    Args:
        pretrained_path: local torchvision ResNet-18 state dict; conv1 is tiled
            to 72 channels and divided by 24.
        width: channel multiplier of encoder and decoder (1.0: the paper's).
    """

    uses_orb = True
    in_channels = 2 * RGB_CHANNELS + 2 * ORB_CHANNELS

    def _build(self, pretrained_path: str | Path | None, width: float, scale: tuple[float, float]) -> None:
        # the ORB channels' first conv reads only the keypoints (found from the two flag channels)
        self.encoder = resnet_encoder(18, self.in_channels, pretrained_path, width=width,
                                      sparse_from=2 * RGB_CHANNELS,
                                      flag_channels=(2 * RGB_CHANNELS, 2 * RGB_CHANNELS + ORB_CHANNELS))
        self.decoder = PoseDecoder(num_inputs=1, in_channels=self.encoder.num_ch_enc[-1], hidden=int(256 * width),
                                   scale=scale)

    def forward(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor) -> torch.Tensor:
        """Relative pose of the pair.

        Args:
            rgb_pair: (B, 6, H, W) = [rgb_t, rgb_s].
            orb_pair: (B, 66, H, W) = [orb_t, orb_s].

        Returns:
            (B, 6) = [tx, ty, tz, rx, ry, rz].
        """
        _check_pair("PoseNetConcat", rgb_pair, 2 * RGB_CHANNELS, "rgb_pair")
        _check_pair("PoseNetConcat", orb_pair, 2 * ORB_CHANNELS, "orb_pair")
        _check_same_size("PoseNetConcat", rgb_pair, orb_pair)
        return self._output(rgb_pair, orb_pair)

    def _inputs(self, rgb_pair, orb_pair):
        x = self.encoder.conv1.sparse_input(torch.cat([rgb_pair, orb_pair], dim=1))  # (B, 72, H, W)
        return [(x, (2 * RGB_CHANNELS, 2 * ORB_CHANNELS))]

    def _pose(self, x: torch.Tensor) -> torch.Tensor:
        return self.decoder([self.encoder(x)[-1]])


class CrossAttention(nn.Module):
    """Multi-head cross-attention on layer-4 maps, queries from ORB, keys/values from RGB.

    ``q_map = reduce_orb(orb)``, ``kv_map = reduce_rgb(rgb)`` (1x1 convs
    ``512 -> 128``; one shared conv for K and V), flattened to h*w tokens;
    ``Q, K, V = q(q_map), k(kv_map), v(kv_map)`` (Linear ``128 -> 128``);
    ``heads`` heads of ``128 / heads`` dims; ``softmax(Q K^T / sqrt(d))`` over
    the keys; the heads are joined back to (B, 128, h, w) and expanded by a 1x1
    conv ``128 -> 512``. No residual, normalisation or positional encoding.

    Args:
        channels: channels of the input maps and of the output (512).
        dim: attention width (128).
        heads: number of heads (8).
    """

    def __init__(self, channels: int = 512, dim: int = 128, heads: int = 8) -> None:
        super().__init__()
        if dim % heads:
            raise InvalidValueError(f"dim ({dim}) must be a multiple of heads ({heads})")
        self.channels = channels
        self.dim = dim
        self.heads = heads
        self.head_dim = dim // heads
        self.reduce_orb = nn.Conv2d(channels, dim, kernel_size=1)
        self.reduce_rgb = nn.Conv2d(channels, dim, kernel_size=1)
        self.q = nn.Linear(dim, dim)
        self.k = nn.Linear(dim, dim)
        self.v = nn.Linear(dim, dim)
        self.expand = nn.Conv2d(dim, channels, kernel_size=1)

    def forward(self, orb: torch.Tensor, rgb: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Attend from ORB positions to RGB positions.

        Args:
            orb: (B, 512, h, w) ORB layer-4 map (queries).
            rgb: (B, 512, h, w) RGB layer-4 map (keys and values).

        Returns:
            out (B, 512, h, w) and weights (B, heads, h*w, h*w), each row
            (query) summing to 1 over the keys.
        """
        if orb.dim() != 4 or orb.shape[1] != self.channels or orb.shape != rgb.shape:
            raise InvalidValueError(
                f"CrossAttention expects orb and rgb: (B, {self.channels}, h, w), same shape, "
                f"got {tuple(orb.shape)} and {tuple(rgb.shape)}"
            )
        b, _, h, w = orb.shape
        q_tokens = self.reduce_orb(orb).flatten(2).transpose(1, 2)  # (B, hw, dim)
        kv_tokens = self.reduce_rgb(rgb).flatten(2).transpose(1, 2)  # (B, hw, dim)

        def split(t: torch.Tensor) -> torch.Tensor:  # (B, hw, dim) -> (B, heads, hw, head_dim)
            return t.reshape(b, h * w, self.heads, self.head_dim).transpose(1, 2)

        q, k, v = split(self.q(q_tokens)), split(self.k(kv_tokens)), split(self.v(kv_tokens))
        weights = torch.softmax(q @ k.transpose(-2, -1) / math.sqrt(self.head_dim), dim=-1)
        out = (weights @ v).transpose(1, 2).reshape(b, h * w, self.dim)  # (B, hw, dim)
        out = out.transpose(1, 2).reshape(b, self.dim, h, w)
        return self.expand(out), weights


class PoseNetAttention(_PoseNet):
    """ORB-SfMLearner's pose network: RGB and ORB encoders joined by cross-attention.

    RGB ResNet-18 (6 ch) and ORB ResNet-18 (66 ch); :class:`CrossAttention` on
    their layer-4 maps (B, 512, H/32, W/32) with Q from ORB and K, V from RGB;
    a :class:`PoseDecoder` with two inputs: [RGB layer-4, attention output].

    Args:
        pretrained_path: local torchvision ResNet-18 state dict for both
            encoders (conv1 tiled and divided by 2 and by 22).
        width: channel multiplier of encoders, attention width (128) and decoder
            (1.0: the paper's); the 8 heads stay.
    """

    uses_orb = True

    def _build(self, pretrained_path: str | Path | None, width: float, scale: tuple[float, float]) -> None:
        self.rgb_encoder = resnet_encoder(18, 2 * RGB_CHANNELS, pretrained_path, width=width)
        self.orb_encoder = resnet_encoder(18, 2 * ORB_CHANNELS, pretrained_path, width=width,
                                          sparse_from=0, flag_channels=(0, ORB_CHANNELS))
        c = self.rgb_encoder.num_ch_enc[-1]
        self.attention = CrossAttention(channels=c, dim=int(128 * width), heads=8)
        self.decoder = PoseDecoder(num_inputs=2, in_channels=c, hidden=int(256 * width), scale=scale,
                                   shared_squeeze=self.shared_squeeze)

    def forward(
        self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor, return_attention: bool = False
    ) -> torch.Tensor | tuple[torch.Tensor, torch.Tensor]:
        """Relative pose of the pair.

        Args:
            rgb_pair: (B, 6, H, W) = [rgb_t, rgb_s].
            orb_pair: (B, 66, H, W) = [orb_t, orb_s].
            return_attention: also return the attention weights.

        Returns:
            (B, 6) = [tx, ty, tz, rx, ry, rz]; with ``return_attention``
            ``(pose, weights)``, weights (B, 8, hw, hw), hw = ceil(H/32) * ceil(W/32)
            ((B, 8, 208, 208) at 832x256).
        """
        _check_pair("PoseNetAttention", rgb_pair, 2 * RGB_CHANNELS, "rgb_pair")
        _check_pair("PoseNetAttention", orb_pair, 2 * ORB_CHANNELS, "orb_pair")
        _check_same_size("PoseNetAttention", rgb_pair, orb_pair)
        if not return_attention:
            return self._output(rgb_pair, orb_pair)
        pose = self._output(rgb_pair, orb_pair)
        weights = self._attend(rgb_pair, orb_pair)[2]
        return pose, weights

    def _attend(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor) -> tuple[torch.Tensor, ...]:
        f_rgb = self.rgb_encoder(rgb_pair)[-1]
        f_orb = self.orb_encoder(orb_pair)[-1]
        attended, weights = self.attention(f_orb, f_rgb)
        return f_rgb, attended, weights

    def _inputs(self, rgb_pair, orb_pair):
        return [(rgb_pair, (2 * RGB_CHANNELS,)), (self.orb_encoder.conv1.sparse_input(orb_pair), (2 * ORB_CHANNELS,))]

    def _pose(self, rgb_pair: torch.Tensor, orb_pair: torch.Tensor) -> torch.Tensor:
        f_rgb, attended, _ = self._attend(rgb_pair, orb_pair)
        return self.decoder([f_rgb, attended])


POSENETS = {"baseline": PoseNetBaseline, "concat": PoseNetConcat, "attention": PoseNetAttention}


def make_posenet(kind: str, pretrained_path: str | Path | None = None, width: float = 1.0,
                 scale: tuple[float, float] = (POSE_SCALE, POSE_SCALE), antisymmetric: bool = False,
                 mirror: bool = False, shared_squeeze: bool = False) -> nn.Module:
    """The pose network named ``kind``.

    Args:
        kind: "baseline", "concat" or "attention".
        pretrained_path: local torchvision ResNet-18 state dict, or None.
        width: channel multiplier (1.0: the paper's networks).
        scale: (translation, rotation) output factors (see :class:`PoseDecoder`).
        antisymmetric: pose(s, t) = -pose(t, s) by construction (see :class:`_PoseNet`).
        mirror: pose of mirrored frames = mirrored pose, by construction.
        shared_squeeze: the attention PoseNet's decoder applies one squeeze conv to
            both its inputs (released) instead of one each; no effect on the others.

    Returns:
        the network; ``net(rgb_pair (B, 6, H, W), orb_pair (B, 66, H, W)) -> (B, 6)``.
    """
    if kind not in POSENETS:
        raise InvalidValueError(f"pose network kind must be one of {sorted(POSENETS)}, got {kind!r}")
    return POSENETS[kind](pretrained_path=pretrained_path, width=width, scale=tuple(scale),
                          antisymmetric=antisymmetric, mirror=mirror, shared_squeeze=shared_squeeze)
