"""The authors' released checkpoints, renamed into this project's models.

The released ORB-SfMLearner code (the SG-VO fork of PeaceNeil/ORB-SfMLearner,
``models/PoseResNet.py`` and ``models/DispResNet.py``, SC-SfMLearner lineage)
saves ``{"epoch": int, "state_dict": ...}`` per network (``dispnet_*.pth.tar``,
``exp_pose_*.pth.tar``). Its modules hold the same layers as ours under other
names; only two things differ beyond names, and both are handled here:

* the attention PoseNet's decoder applies ONE squeeze conv to both of its
  inputs (RGB layer 4 and the attention output); ours does too when built with
  ``shared_squeeze`` (what :func:`import_released` builds), else the shared
  weights are copied into one conv per input (identical outputs, but further
  training or SOA would update the two copies apart);
* the concat PoseNet stacks each frame as [rgb (3), orb (33)], so its 72 input
  channels are ``[rgb_t, orb_t, rgb_s, orb_s]``; ours are
  ``[rgb_t, rgb_s, orb_t, orb_s]``, so conv1's input channels are permuted.

torchvision's unused ``fc`` layer, which the released encoders keep, is dropped.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Mapping

import torch

from orbsfm.errors import InputError, InvalidKeyError, describe

# released PoseResNet (attention) -> ours
_POSE_ATTENTION = [
    (r"^encoder_rgb\.encoder\.", "rgb_encoder."),
    (r"^encoder_orb\.encoder\.", "orb_encoder."),
    (r"^crossAttention\.proj_in_q\.", "attention.reduce_orb."),
    (r"^crossAttention\.proj_in_kv\.", "attention.reduce_rgb."),
    (r"^crossAttention\.Wq\.", "attention.q."),
    (r"^crossAttention\.Wk\.", "attention.k."),
    (r"^crossAttention\.Wv\.", "attention.v."),
    (r"^crossAttention\.proj_out\.", "attention.expand."),
]
# SC-SfMLearner PoseResNet (baseline) and PoseResNet_concat
_POSE_SINGLE = [(r"^encoder\.encoder\.", "encoder.")]
_POSE_DECODER = [(r"^decoder\.net\.1\.", "decoder.pose0."), (r"^decoder\.net\.2\.", "decoder.pose1."),
                 (r"^decoder\.net\.3\.", "decoder.pose2.")]
_DROP = re.compile(r"(^|\.)encoder\.fc\.")


def _rename(key: str, rules) -> str | None:
    for pattern, repl in rules:
        if re.search(pattern, key):
            return re.sub(pattern, repl, key)
    return None


def _released_state(path: str | Path) -> dict[str, torch.Tensor]:
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise InputError(path, "checkpoint not found") from None
    except Exception as e:  # noqa: BLE001 - a pickle or zip error: say which file
        raise InputError(path, f"not a loadable checkpoint ({describe(e)})") from None
    state = obj.get("state_dict", obj) if isinstance(obj, Mapping) else None
    if not isinstance(state, Mapping) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise InputError(path, "expected a dict with a 'state_dict' of tensors (the released format)")
    return {k.removeprefix("module."): v for k, v in state.items()}


def convert_pose(state: Mapping[str, torch.Tensor], posenet: str, shared_squeeze: bool = True
                 ) -> dict[str, torch.Tensor]:
    """A released PoseNet state dict under this project's names.

    Args:
        state: the released ``state_dict``.
        posenet: "baseline", "concat" or "attention".
        shared_squeeze: for a PoseNet built with one squeeze conv (the released
            structure); False copies it into each of the attention decoder's two.

    Raises:
        KeyError: a released key with no counterpart (the message names it).
    """
    rules = (_POSE_ATTENTION if posenet == "attention" else _POSE_SINGLE) + _POSE_DECODER
    out: dict[str, torch.Tensor] = {}
    for key, value in state.items():
        if _DROP.search(key):
            continue
        if key.startswith("decoder.net.0."):
            suffix = key.removeprefix("decoder.net.0.")
            for i in range(2 if posenet == "attention" and not shared_squeeze else 1):
                out[f"decoder.squeeze.{i}.{suffix}"] = value.clone()
            continue
        new = _rename(key, rules)
        if new is None:
            raise InvalidKeyError(f"released PoseNet key {key!r} has no counterpart in the {posenet} PoseNet")
        out[new] = value
    if posenet == "concat" and "encoder.conv1.weight" in out:
        w = out["encoder.conv1.weight"]  # (64, 72, 7, 7): [rgb_t, orb_t, rgb_s, orb_s]
        if w.shape[1] != 72:
            raise InvalidKeyError(f"concat PoseNet conv1 has {w.shape[1]} input channels, expected 72")
        order = [*range(0, 3), *range(36, 39), *range(3, 36), *range(39, 72)]
        out["encoder.conv1.weight"] = w[:, order].clone()
    return out


def convert_depth(state: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A released DispResNet state dict under this project's names.

    The released decoder is a ModuleList over monodepth2's conv dict, in the
    order (upconv 4,0) (4,1) (3,0) ... (0,1), then dispconv 0..3.
    """
    out: dict[str, torch.Tensor] = {}
    for key, value in state.items():
        if _DROP.search(key):
            continue
        if key.startswith("encoder.encoder."):
            out["encoder." + key.removeprefix("encoder.encoder.")] = value
            continue
        m = re.match(r"^decoder\.decoder\.(\d+)\.(.*)$", key)
        if m is None:
            raise InvalidKeyError(f"released DispNet key {key!r} has no counterpart in DepthNet")
        idx, rest = int(m.group(1)), m.group(2)
        if idx < 10:
            stage, second = 4 - idx // 2, idx % 2
            out[f"decoder.upconv{second}.{stage}.{rest}"] = value
        elif idx < 14:
            out[f"decoder.dispconv.{idx - 10}.{rest}"] = value
        else:
            raise InvalidKeyError(f"released DispNet key {key!r}: decoder index {idx} beyond the 14 convs")
    return out


def import_released(pose_path: str | Path, disp_path: str | Path, posenet: str,
                    depth_encoder: int) -> tuple[torch.nn.Module, torch.nn.Module]:
    """(depth_net, pose_net) holding the released weights, loaded strictly; the attention
    PoseNet with the released single squeeze conv."""
    from orbsfm.models.depth import DepthNet
    from orbsfm.models.pose import make_posenet

    depth_net, pose_net = DepthNet(depth_encoder), make_posenet(posenet, shared_squeeze=True)
    for net, path, convert in ((pose_net, pose_path, lambda s: convert_pose(s, posenet)),
                               (depth_net, disp_path, convert_depth)):
        try:
            converted = convert(_released_state(path))
            missing, unexpected = net.load_state_dict(converted, strict=False)
        except (KeyError, RuntimeError) as e:
            raise InputError(path, str(e).strip('"')) from None
        if missing or unexpected:
            raise InputError(path, f"does not match the {type(net).__name__} "
                                   f"(missing {sorted(missing)[:5]}, unexpected {sorted(unexpected)[:5]})")
    return depth_net, pose_net
