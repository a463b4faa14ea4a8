"""One training step and SOA of config/kitti.yaml against the released code's own files.

    .venv/bin/python benchmarks/release_parity.py --release DIR --deps DIR [--batch 4]
        [--parts orb loss step soa] [--json OUT.json]

``--release`` is a work tree of AreebaAzizRajput/SG-VO at commit 1502032 (its
``loss_functions.py``, ``inverse_warp.py``, ``custom_transforms.py``, ``utils.py``,
``models/`` and ``test_vo_online.py`` are imported from there, never copied);
``--deps`` a pip ``--target`` folder with what it imports that orbsfm does not
(einops, path, imageio, scikit-image with scipy, blessings, progressbar2). Run it in a
scratch folder outside the repository, e.g.::

    git -C <mirror> show 1502032:<file> ...   # every .py / .sh of the release into /tmp/sgvo
    .venv/bin/pip install --target /tmp/sgvo-deps einops path imageio scikit-image scipy blessings progressbar2
    # then remove the numpy and packaging it brought along (the venv's own are used)

The release no longer imports on current libraries, so three shims are applied
in this process, none of which changes what it computes: matplotlib's removed
``cm.get_cmap``; torchvision's ResNet builders given ``pretrained`` positionally;
and the ImageNet download its PoseNet constructor attempts (the weights it
fetches are replaced by the checkpoint's at once).

Frames: real KITTI. Four KITTI-raw colour frames (training) and five odometry 06
frames (SOA) from ``$ORBSFM_REFERENCE_DIR/real_frames``, written as a KITTI
odometry tree and prepared at 832x256 by ``orbsfm prepare``; ORB by ``orbsfm orb``
with config/kitti.yaml's parameters. The release gets the prepared store's very
uint8 frames and runs its own ``extract_orb`` on them.

Weights: the release's networks with a seeded random initialisation (no
checkpoint is published), saved in its format and imported by this project's
converters, so both sides hold the same weights.

Parts (each prints a table; ``--json`` writes every figure):

* ``orb``: the release's 36-channel map (its ``extract_orb`` / 255) against
  orbsfm's ORB store densified with kitti.yaml's options.
* ``loss``: given the release's depths and poses, orbsfm's ``snippet_loss``
  term by term, with orbsfm's default loss options ("before") and with
  ``RELEASED_LOSS`` ("after").
* ``step``: the Trainer built from config/kitti.yaml ("after"; "before" = the
  same with every released behaviour set back to orbsfm's default) does one
  step on a batch of ``--batch`` snippets (a mixed flip), the release does its
  ``train.py`` step (compute_depth, compute_pose_with_inv, its losses, Adam as
  built there); loss terms and every parameter after the step.
* ``soa``: the release's ``test_vo_online.py main()`` (the flags of
  ``scripts/test_kitti_vo_online.sh``, ``--select-best 1`` and ``0``) against
  ``orbsfm adapt``'s loop at kitti.yaml's ``released`` setting (and without
  selection): the pass kept per snippet and every pair's pose.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- the release, importable
def shim_release(release: Path, deps: Path) -> None:
    """Put the release and its extra packages on sys.path; patch what current libraries removed."""
    import matplotlib
    import matplotlib.cm
    import torch
    import torchvision.models as tvm

    sys.path[:0] = [str(release), str(deps)]
    if not hasattr(matplotlib.cm, "get_cmap"):
        matplotlib.cm.get_cmap = lambda name, lut=None: matplotlib.colormaps[name].resampled(lut) if lut \
            else matplotlib.colormaps[name]
    for depth in (18, 34, 50, 101, 152):  # the release calls resnetNN(pretrained) positionally
        builder = getattr(tvm, f"resnet{depth}")
        if getattr(builder, "_parity_shim", False):
            continue
        shim = (lambda b: lambda pretrained=False, **kw: b(**{"weights": None, **kw}))(builder)
        shim._parity_shim = True
        setattr(tvm, f"resnet{depth}", shim)
    # its multi-image encoder downloads ImageNet weights when pretrained; a fresh state dict of the
    # right architecture stands in (the checkpoint's weights replace it right after)
    tvm.resnet.model_urls = {f"resnet{d}": f"resnet{d}" for d in (18, 50)}
    torch.utils.model_zoo.load_url = lambda url, *a, **k: getattr(tvm, url)().state_dict()


def release_networks(seed: int):
    """The release's DispResNet-50 and attention PoseResNet, seeded random weights, with the
    output biases set so that depth is about 9 m and the pose about 0.5 m forward.

    At a random initialisation the PoseNet predicts almost no motion, so the warped and the
    unwarped errors tie at nearly every pixel and round-off decides the auto-mask: a
    comparison of two implementations would then measure float noise, not behaviour.
    """
    import torch
    import models as rel_models  # the release's package

    torch.manual_seed(seed)
    disp = rel_models.DispResNet(50, False)
    pose = rel_models.PoseResNet(18, False)
    with torch.no_grad():
        disp.decoder.convs[("dispconv", 0)].conv.bias.fill_(-4.6)  # 10 sigmoid(-4.6) + 0.01 = 0.11: depth 9 m
        pose.decoder.convs[("pose", 2)].bias.copy_(torch.tensor([0.0, 0.0, 50.0, 0.0, 0.0, 0.0]))  # x 0.01
    return disp, pose


# --------------------------------------------------------------------------- data
def write_odometry_tree(root: Path, reference: Path) -> None:
    """Sequence 00: 4 KITTI-raw colour frames (2011_09_28); 06: 5 odometry frames (gray as RGB)."""
    import cv2

    raw = reference / "real_frames" / "kitti_raw_2011_09_28_color"
    odo = reference / "real_frames" / "kitti_odometry_06_gray"
    p2 = next(line.split(":", 1)[1] for line in (raw / "calib_cam_to_cam_excerpt.txt").read_text().splitlines()
              if line.startswith("P_rect_02:"))
    seqs = {"00": (sorted((raw / "image_02" / "data").glob("*.png"))[:4], p2.split()),
            "06": (sorted((odo / "image_0").glob("*.png"))[:5],
                   (odo / "calib.txt").read_text().splitlines()[0].split())}
    for name, (frames, P) in seqs.items():
        d = root / "sequences" / name / "image_2"
        d.mkdir(parents=True, exist_ok=True)
        for i, f in enumerate(frames):
            img = cv2.imread(str(f), cv2.IMREAD_COLOR)  # gray files come back as 3 equal channels
            cv2.imwrite(str(d / f"{i:06d}.png"), img)
        calib = "".join(f"P{c}: {' '.join(P)}\n" for c in range(4))
        (d.parent / "calib.txt").write_text(calib)
        (d.parent / "times.txt").write_text("".join(f"{0.1 * i:.6e}\n" for i in range(len(frames))))


def orbsfm_cli(*argv: str) -> None:
    from orbsfm.cli.main import main

    if main(list(argv)) != 0:
        raise SystemExit(f"orbsfm {' '.join(argv)} failed")


def prepare(work: Path, reference: Path, kitti: dict) -> dict:
    """Prepared stores and ORB stores (gray bgr: kitti.yaml; rgb: the old default)."""
    write_odometry_tree(work / "odometry", reference)
    out = {}
    orb = kitti["orb"]
    for seq in ("00", "06"):
        store = work / "prepared" / f"{seq}.zarr"
        if not store.exists():
            orbsfm_cli("prepare", "kitti-odometry", "--root", str(work / "odometry"), "--sequence", seq,
                       "--size", "832x256", "--interpolation", kitti["prepare"]["interpolation"], "--out", str(store))
        stores = {"prepared": store}
        for gray in ("bgr", "rgb"):
            o = work / "orb" / gray / f"{seq}.zarr"
            if not o.exists():
                orbsfm_cli("orb", "--store", str(store), "--out", str(o), "--nfeatures", str(orb["nfeatures"]),
                           "--scale-factor", str(orb["scale_factor"]), "--nlevels", str(orb["nlevels"]),
                           "--edge-threshold", str(orb["edge_threshold"]), "--first-level", str(orb["first_level"]),
                           "--wta-k", str(orb["wta_k"]), "--score-type", orb["score_type"],
                           "--patch-size", str(orb["patch_size"]), "--fast-threshold", str(orb["fast_threshold"]),
                           "--gray", gray)
            stores[gray] = o
        out[seq] = stores
    return out


def rel(a, b) -> float:
    """||a - b|| / ||b|| (0 when both are 0)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / nb) if nb else float(np.linalg.norm(a - b))


# --------------------------------------------------------------------------- options
def kitti_options():
    """(after, before): RunOptions of config/kitti.yaml's attention run, and the same with every
    released behaviour set back to orbsfm's default (the paper config before issue 20)."""
    import yaml

    from orbsfm.models.loss_options import LossOptions
    from orbsfm.train.options import DensifyOptions, RunOptions

    kitti = yaml.safe_load((REPO / "config" / "kitti.yaml").read_text())
    after = RunOptions.from_mapping({**kitti["training"]["defaults"], "posenet": "attention", "num_workers": 0})
    before = replace(after, loss=LossOptions(), flip_cx="w-1-cx", depth_batches="snippet", pose_shared_squeeze=False,
                     densify=DensifyOptions())
    return kitti, after, before


# --------------------------------------------------------------------------- orb
def release_snippet(frames: list[np.ndarray], K: np.ndarray, flip: bool):
    """The release's SequenceFolder.__getitem__ on uint8 RGB frames [tgt, ref0, ref1]: its
    extract_orb, then its Compose([RandomHorizontalFlip, ArrayToTensor, Normalize])."""
    import random

    import custom_transforms
    from utils import extract_orb

    maps = [extract_orb(f).astype(np.float32) for f in frames]
    transform = custom_transforms.Compose([custom_transforms.RandomHorizontalFlip(), custom_transforms.ArrayToTensor(),
                                           custom_transforms.Normalize(mean=[0.45] * 3, std=[0.225] * 3)])
    state = random.getstate()
    random.random = (lambda: 0.0) if flip else (lambda: 0.99)  # its flip draws random.random() < 0.5
    try:
        imgs, intr = transform(maps, np.copy(K).astype(np.float32))
    finally:
        del random.random  # back to the module's own function
        random.setstate(state)
    return imgs, intr


def part_orb(stores: dict, options) -> dict:
    import torch

    from orbsfm.io.store import open_prepared
    from orbsfm.orb.dense import densify
    from orbsfm.orb.store import open_orb
    from utils import extract_orb

    out = {}
    for label, gray, dens in (("after", "bgr", options[0].densify), ("before", "rgb", options[1].densify)):
        prep, orb = open_prepared(stores["00"]["prepared"]), open_orb(stores["00"][gray])
        frames = prep.frames(0, len(prep))
        f = orb.frames(0, len(prep))
        ours = densify(torch.from_numpy(f.xy), torch.from_numpy(f.descriptors), torch.from_numpy(f.response),
                       torch.from_numpy(f.count.astype(np.int64)), *frames.shape[1:3], flag_value=dens.flag_value,
                       rounding=dens.rounding, collisions=dens.collisions).numpy()
        theirs = np.stack([extract_orb(x)[..., 3:].astype(np.float32) / 255 for x in frames]).transpose(0, 3, 1, 2)
        flags_o, flags_t = ours[:, 0] > 0, theirs[:, 0] > 0
        out[label] = {"keypoint_pixels_release": int(flags_t.sum()), "keypoint_pixels_orbsfm": int(flags_o.sum()),
                      "pixels_differing": int((np.abs(ours - theirs) > 1e-6).any(1).sum()),
                      "max_abs_diff": float(np.abs(ours - theirs).max())}
    return out


# --------------------------------------------------------------------------- loss and step
def batch_and_flips(stores: dict, options, batch: int, iteration: int, gray: str = "bgr"):
    """``batch`` snippets of sequence 00 (ORB of the ``gray`` store) and the flips the Trainer draws at ``iteration``."""
    import torch

    from orbsfm.data.snippets import SnippetDataset

    ds = SnippetDataset([stores["00"]["prepared"]], [stores["00"][gray]], length=3)
    items = [ds[i % len(ds)] for i in range(batch)]
    g = torch.Generator().manual_seed(options.seed * 7919 + iteration)  # the Trainer's flip draw
    flips = (torch.rand(batch, generator=g) < 0.5).tolist()
    return items, flips


def release_batch(items, flips):
    import torch

    tgt, refs, intr = [], [[], []], []
    for item, flip in zip(items, flips):
        frames = (item["rgb"].permute(0, 2, 3, 1).numpy() * 255).round().astype(np.uint8)
        imgs, K = release_snippet([frames[1], frames[0], frames[2]], item["K"].numpy(), flip)
        tgt.append(imgs[0])
        refs[0].append(imgs[1])
        refs[1].append(imgs[2])
        intr.append(torch.from_numpy(K))
    return torch.stack(tgt), [torch.stack(r) for r in refs], torch.stack(intr)


AUTO_MASK = 1  # train.sh's --with-auto-mask; --auto-mask-off sets 0 here and auto_mask false on orbsfm's side
DOUBLE = False  # --dtype float64: SOA in double on both sides too


def release_step(disp, pose, tgt, refs, K, weights, lr, step: bool = True, _look: bool = False):
    """train.py's train() body for one batch, with its functions: depths, poses, losses, Adam."""
    import torch
    from loss_functions import compute_photo_and_geometry_loss, compute_smooth_loss
    from utils import compute_depth, compute_pose_with_inv

    disp.train()
    pose.train()
    if not step:
        with torch.no_grad():
            return release_step(disp, pose, tgt, refs, K, weights, lr, step=True, _look=True)
    tgt3, refs3 = tgt[:, :3], [r[:, :3] for r in refs]
    tgt_depth, ref_depths = compute_depth(disp, tgt3, refs3)
    poses, poses_inv = compute_pose_with_inv(pose, tgt, refs)
    # scripts/train.sh: --num-scales 1 --with-ssim 1 --with-mask 1 --with-auto-mask 1 --padding-mode border
    l1, l3 = compute_photo_and_geometry_loss(tgt3, refs3, K, tgt_depth, ref_depths, poses, poses_inv, 1, 1, 1,
                                             AUTO_MASK, "border")
    l2 = compute_smooth_loss(tgt_depth, tgt3, ref_depths, refs3)
    loss = weights.photometric * l1 + weights.smoothness * l2 + weights.geometry * l3
    if not _look:  # train.py's build_optimizer: two groups, betas (--momentum 0.9, --beta 0.999), no weight decay
        opt = torch.optim.Adam([{"params": disp.parameters(), "lr": lr}, {"params": pose.parameters(), "lr": lr}],
                               betas=(0.9, 0.999), weight_decay=0)
        opt.zero_grad()
        loss.backward()
        opt.step()
    terms = {k: float(v.detach()) for k, v in (("photometric", l1), ("smoothness", l2), ("geometry", l3),
                                                ("total", loss))}
    return terms, tgt_depth, ref_depths, poses, poses_inv


def load_release_weights_into(trainer, disp, pose, shared: bool) -> None:
    from orbsfm.models.released import convert_depth, convert_pose

    trainer.depth_net.load_state_dict(convert_depth(disp.state_dict()), strict=True)
    trainer.pose_net.load_state_dict(convert_pose(pose.state_dict(), "attention", shared_squeeze=shared), strict=True)


def orbsfm_step(trainer, collated, dtype) -> dict[str, float]:
    """One ``Trainer.step`` in float32; in float64, the same methods on a double copy of its inputs
    (the Trainer's data path is float32): process_batch, compute_losses, backward, Adam."""
    import torch

    if dtype == torch.float32:
        return trainer.step(collated)
    inputs = trainer.process_batch(collated, trainer.iteration)
    inputs = {k: v.to(dtype) if isinstance(v, torch.Tensor) and v.is_floating_point() else v for k, v in inputs.items()}
    losses = trainer.compute_losses(inputs)
    for group in trainer.optimizer.param_groups:
        group["lr"] = trainer.opt.lr_at(trainer.iteration)
    trainer.optimizer.zero_grad(set_to_none=True)
    losses["total"].backward()
    trainer.optimizer.step()
    return {k: float(v.detach()) for k, v in losses.items()}


def part_loss_and_step(stores: dict, options, batch: int, parts: list[str], seed: int, work: Path,
                       dtype_name: str = "float32") -> dict:
    import torch

    from orbsfm.models.losses import snippet_loss
    from orbsfm.models.released import convert_depth, convert_pose
    from orbsfm.train.trainer import Trainer

    after, before = options
    # an iteration whose flip draw flips some snippets and not others
    iteration = next(i for i in range(100) if 0 < sum(batch_and_flips(stores, after, batch, i)[1]) < batch)
    items, flips = batch_and_flips(stores, after, batch, iteration)
    tgt, refs, K = release_batch(items, flips)
    dtype = getattr(torch, dtype_name)
    tgt, refs, K = tgt.to(dtype), [r.to(dtype) for r in refs], K.to(dtype)
    disp0, pose0 = (net.to(dtype) for net in release_networks(seed))
    out: dict = {"batch": batch, "flips": flips, "iteration": iteration}

    if "loss" in parts:  # the loss alone, on the release's depths and poses
        disp, pose = copy.deepcopy(disp0), copy.deepcopy(pose0)
        terms, td, rd, poses, poses_inv = release_step(disp, pose, tgt, refs, K, after.weights, after.lr, step=False)
        with torch.no_grad():
            depths = torch.stack([rd[0][0], td[0], rd[1][0]], 1)
            pose_dict = {"tgt_to_ref0": poses[0], "tgt_to_ref2": poses[1],
                         "ref0_to_tgt": poses_inv[0], "ref2_to_tgt": poses_inv[1]}
            net_rgb = torch.stack([refs[0][:, :3], tgt[:, :3], refs[1][:, :3]], 1)
            unit = net_rgb * 0.225 + 0.45
            w = after.weights
            for label, opt in (("after", after), ("before", before)):
                imgs = net_rgb if opt.loss.images == "normalised" else unit
                ours = snippet_loss(imgs, depths, pose_dict, K, weights=(w.photometric, w.smoothness, w.geometry),
                                    **opt.loss.pair_options())
                out.setdefault("loss", {})[label] = {k: rel(float(ours[k]), terms[k]) for k in terms}
            # the floor: the release's own loss when its depths move by about one unit in the last place
            from loss_functions import compute_photo_and_geometry_loss
            g = torch.Generator().manual_seed(5)
            ulp = torch.finfo(dtype).eps
            nudge = lambda d: d * (1 + ulp * torch.randn(d.shape, generator=g, dtype=d.dtype))
            t3, r3 = tgt[:, :3], [r[:, :3] for r in refs]
            l1, l3 = compute_photo_and_geometry_loss(t3, r3, K, [nudge(td[0])], [[nudge(rd[0][0])], [nudge(rd[1][0])]],
                                                     poses, poses_inv, 1, 1, 1, AUTO_MASK, "border")
            out["loss"]["release_itself_depth_x_(1+ulp*randn)"] = {"photometric": rel(float(l1), terms["photometric"]),
                                                             "geometry": rel(float(l3), terms["geometry"])}
        out["loss"]["release_terms"] = terms
        del disp, pose, td, rd, poses, poses_inv, depths

    if "step" in parts:
        disp, pose = copy.deepcopy(disp0), copy.deepcopy(pose0)
        terms, td, rd, r_poses, r_poses_inv = release_step(disp, pose, tgt, refs, K, after.weights, after.lr,
                                                           step=True)
        r_depths = torch.stack([rd[0][0], td[0], rd[1][0]], 1).detach()
        r_pose = torch.stack([r_poses[0], r_poses_inv[0], r_poses[1], r_poses_inv[1]], 1).detach()
        theirs_d, theirs_p = convert_depth(disp.state_dict()), convert_pose(pose.state_dict(), "attention")
        grad = lambda net: {k: (p.grad if p.grad is not None else torch.zeros_like(p)) for k, p in
                            net.named_parameters()}
        g_d, g_p = convert_depth(grad(disp)), convert_pose(grad(pose), "attention")
        start_d = convert_depth(disp0.state_dict())
        out["step"] = {"release_terms": terms}
        # "after, dense ORB conv": the ORB encoder's first convolution computed densely, as the release
        # does, instead of at the keypoints (orbsfm's, the same sum in another order): round-off apart,
        # the auto-mask's ties on flat image regions then break the same way on both sides
        for label, opt in (("after", after), ("after, dense ORB conv", after), ("before", before)):
            from orbsfm.data.snippets import SnippetDataset

            ds = SnippetDataset([stores["00"]["prepared"]], [stores["00"]["rgb" if label == "before" else "bgr"]])
            trainer = Trainer(opt, ds, None, work / f"trainer-{label}", device="cpu")
            trainer.depth_net.to(dtype), trainer.pose_net.to(dtype)
            if "dense" in label:
                trainer.pose_net.orb_encoder.conv1.max_density = -1.0  # sparse_input then keeps the dense map
            load_release_weights_into(trainer, disp0, pose0, opt.pose_shared_squeeze)
            start_p = {k: v.clone() for k, v in trainer.pose_net.state_dict().items()}
            trainer.iteration = iteration
            label_items = batch_and_flips(stores, opt, batch, iteration, "rgb" if label == "before" else "bgr")[0]
            collated = torch.utils.data.default_collate(label_items)
            forward = {}
            with torch.no_grad():  # the step's depths and poses, on copies (train-mode BatchNorm updates its stats)
                probe = copy.copy(trainer)
                probe.depth_net, probe.pose_net = copy.deepcopy(trainer.depth_net), copy.deepcopy(trainer.pose_net)
                inputs = probe.process_batch(collated, iteration)
                inputs = {k: v.to(dtype) if isinstance(v, torch.Tensor) and v.is_floating_point() else v
                          for k, v in inputs.items()}
                depths = probe.predict_depths(inputs["net_rgb"])[0]
                p = probe.predict_poses(inputs["net_rgb"], inputs["orb"])
                poses_o = torch.stack([p["tgt_to_ref0"], p["ref0_to_tgt"], p["tgt_to_ref2"], p["ref2_to_tgt"]], 1)
                forward = {"depth": rel(depths.numpy(), r_depths.numpy()), "pose": rel(poses_o.numpy(),
                                                                                       r_pose.numpy())}
                del probe
            values = orbsfm_step(trainer, collated, dtype)
            ours_d, ours_p = trainer.depth_net.state_dict(), trainer.pose_net.state_dict()
            params = {**{"depth." + n: p for n, p in trainer.depth_net.named_parameters()},
                      **{"pose." + n: p for n, p in trainer.pose_net.named_parameters()}}
            worst_param, worst_update, worst_grad = (0.0, ""), (0.0, ""), (0.0, "")
            grads, far, elements = [], 0, 0
            for name, p in params.items():
                net, key = name.split(".", 1)
                theirs = (theirs_d if net == "depth" else theirs_p)
                start = (start_d if net == "depth" else start_p)
                if key not in theirs:  # the before-structure's second squeeze conv: the release's one
                    key_t = key.replace("squeeze.1.", "squeeze.0.")
                else:
                    key_t = key
                d_param = rel(p.detach().numpy(), theirs[key_t].numpy())
                d_update = rel(p.detach().numpy() - start[key].numpy(), theirs[key_t].numpy() - start[key_t].numpy())
                g_t = (g_d if net == "depth" else g_p)[key_t]
                if label == "before" and key != key_t:  # one release conv's gradient is the sum of ours two
                    g_t = g_t - params[name.replace("squeeze.1.", "squeeze.0.")].grad
                d_grad = rel(p.grad.numpy() if p.grad is not None else 0 * p.detach().numpy(), g_t.numpy())
                grads.append(d_grad)
                # elements whose value differs by more than 1 % of one Adam step (lr): a first Adam step is
                # lr * sign(g), so an element whose gradient is round-off on one side differs by up to 2 lr
                far += int(((p.detach() - theirs[key_t]).abs() > 0.01 * opt.lr).sum())
                elements += p.numel()
                worst_param = max(worst_param, (d_param, name))
                worst_update = max(worst_update, (d_update, name))
                worst_grad = max(worst_grad, (d_grad, name))
            out["step"][label] = {"terms": {k: rel(values[k], terms[k]) for k in terms}, "forward": forward,
                                  "worst_parameter": worst_param, "worst_update": worst_update,
                                  "worst_gradient": worst_grad, "median_gradient": float(np.median(grads)),
                                  "elements_off_by_1pct_of_a_step": far, "elements": elements,
                                  "tensors": len(params)}
            del trainer
    return out


# --------------------------------------------------------------------------- soa
RUNNER = r"""
import json, sys
sys.path[:0] = [{bench!r}]
from release_parity import shim_release
shim_release(__import__('pathlib').Path({release!r}), __import__('pathlib').Path({deps!r}))
import test_vo_online as t
kept = []
orig = t.train
def train(*a, weights_disp_best=None, weights_pose_best=None, **k):
    out = orig(*a, weights_disp_best=weights_disp_best, weights_pose_best=weights_pose_best, **k)
    kept.append(int(out[3] is not weights_pose_best))  # a new best state: the updated pass was kept
    return out
t.train = train
if {double!r}:  # float64: its networks, frames and intrinsics made double, nothing else changed
    import torch
    _load, _init, _loss = t.load_tensor_image, t.init_models, t.compute_photo_and_geometry_loss
    t.load_tensor_image = lambda f, a: _load(f, a).double()
    def init_models(args, device):
        p, d, wp, wd = _init(args, device)
        return p.double(), d.double(), wp, wd
    t.init_models = init_models
    t.compute_photo_and_geometry_loss = lambda tgt, refs, K, *a: _loss(tgt, refs, K.double(), *a)
sys.argv = ['test_vo_online.py'] + {argv!r}
t.main()
json.dump(kept, open({kept!r}, 'w'))
"""


def release_soa(work: Path, release: Path, deps: Path, ckpt: tuple[Path, Path], frames: np.ndarray, K: np.ndarray,
                select_best: int, threads: int) -> tuple[np.ndarray, list[int]]:
    """test_vo_online.py main() with scripts/test_kitti_vo_online.sh's flags on the prepared frames."""
    import cv2

    data = work / "release_soa" / "sequences"
    seq = data / "06" / "image_2"
    seq.mkdir(parents=True, exist_ok=True)
    for i, f in enumerate(frames):  # lossless: the release reads the prepared store's uint8 frames
        cv2.imwrite(str(seq / f"{i:06d}.png"), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    np.savetxt(seq / "cam.txt", K)
    out = work / "release_soa" / f"out{select_best}"
    kept = work / "release_soa" / f"kept{select_best}.json"
    out = out.with_name(out.name + ("" if AUTO_MASK else "-no-auto-mask") + ("-float64" if DOUBLE else ""))
    argv = ["-p", "1", "-s", "0.1", "-c", "0.5", "--img-height", "256", "--img-width", "832", "--sequence", "06",
            "--pretrained-posenet", str(ckpt[0]), "--pretrained-disp", str(ckpt[1]), "--dataset-dir", f"{data}/",
            "--output-dir", f"{out}/", "--epochs", "2", "--lr", "1e-4", "--sequence-length", "3",
            "--resnet-layers", "50", "--select-best", str(select_best), "--with-mask", "1",
            "--with-auto-mask", str(AUTO_MASK),
            "--padding-mode", "border"]
    code = RUNNER.format(bench=str(Path(__file__).parent), release=str(release), deps=str(deps), argv=argv,
                         kept=str(kept), double=DOUBLE)
    env = {**os.environ, "OMP_NUM_THREADS": str(threads), "CUDA_VISIBLE_DEVICES": ""}
    subprocess.run([sys.executable, "-c", code], check=True, cwd=release, env=env, stdout=subprocess.DEVNULL)
    poses = np.loadtxt(f"{out}/06.txt").reshape(-1, 3, 4)
    return poses, json.loads(kept.read_text())


def relative_motions(poses34: np.ndarray) -> np.ndarray:
    """(N, 3, 4) chained camera poses -> (N-1, 6): T = inv(G(t+1)) G(t) (the pair's target -> reference
    motion, since G(t+1) = G(t) inv(T)), as translation and rotation vector."""
    import cv2

    G = np.tile(np.eye(4), (len(poses34), 1, 1))
    G[:, :3] = poses34
    T = np.linalg.inv(G[1:]) @ G[:-1]
    rotvec = np.stack([cv2.Rodrigues(np.ascontiguousarray(R))[0][:, 0] for R in T[:, :3, :3]])
    return np.concatenate([T[:, :3, 3], rotvec], 1)


def orbsfm_soa(ckpt: Path, stores: dict, options, gray: str, before: bool) -> tuple[np.ndarray, list[int]]:
    import torch

    from orbsfm.adapt.soa import adapt_sequence
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.infer.trajectory import load_networks
    from orbsfm.core.trajectory import chain
    from orbsfm.models.geometry import pose_vec2mat, to_homogeneous
    from orbsfm.models.released import convert_pose

    import orbsfm.infer.trajectory as trajectory

    depth_net, pose_net, train_opt = load_networks(ckpt, "cpu")
    batch_inputs = trajectory.batch_inputs
    if DOUBLE:  # the Snippet data path is float32: its outputs made double, as the release's runner does
        depth_net.double()
        trajectory.batch_inputs = lambda *a, **k: tuple(x.double() if isinstance(x, torch.Tensor) and
                                                        x.is_floating_point() else x for x in batch_inputs(*a, **k))
    if before:  # the two-conv decoder the import used to build, the old densification
        from orbsfm.models.pose import make_posenet

        sd = torch.load(ckpt.parent.parent / "released_pose.pt")
        pose_net = make_posenet("attention")
        pose_net.load_state_dict(convert_pose(sd, "attention", shared_squeeze=False))
        pose_net.to(torch.float64 if DOUBLE else torch.float32)
        dense = {"flag_value": 1.0, "rounding": "round", "collisions": "max_response"}
    else:
        from dataclasses import asdict
        dense = asdict(train_opt.densify)
    if DOUBLE:
        pose_net.double()
    ds = SnippetDataset([stores["06"]["prepared"]], [stores["06"][gray]], length=options.snippet_length)
    try:
        vec, rec = adapt_sequence(depth_net, pose_net, ds, options, device="cpu", densify_options=dense)
    finally:
        trajectory.batch_inputs = batch_inputs
    poses = chain(to_homogeneous(pose_vec2mat(torch.from_numpy(vec))).numpy())
    return poses[:, :3], rec.selected[rec.adapted].tolist()


def part_soa(stores: dict, kitti: dict, work: Path, release: Path, deps: Path, seed: int, threads: int,
             select=(1, 0), before_too: bool = True) -> dict:
    import torch

    from orbsfm.adapt.options import SoaOptions
    from orbsfm.io.store import open_prepared

    disp, pose = release_networks(seed + 1)
    ckdir = work / "released"
    ckdir.mkdir(parents=True, exist_ok=True)
    pose_path, disp_path = ckdir / "exp_pose_model_best.pth.tar", ckdir / "dispnet_model_best.pth.tar"
    torch.save({"epoch": 1, "state_dict": pose.state_dict()}, pose_path)
    torch.save({"epoch": 1, "state_dict": disp.state_dict()}, disp_path)
    torch.save(pose.state_dict(), ckdir / "released_pose.pt")
    orbsfm_cli("import-checkpoint", "--pose", str(pose_path), "--disp", str(disp_path), "--out", str(ckdir / "run"))
    ckpt = ckdir / "run" / "checkpoint_best.pt"
    prep = open_prepared(stores["06"]["prepared"])
    frames, K = prep.frames(0, len(prep)), prep.K
    released = SoaOptions.from_mapping(kitti["adaptation"]["released"])
    old = SoaOptions(iterations=1, selection_loss="photometric")  # kitti.yaml's `released` before issue 20
    out = {}
    for select_best in select:
        theirs, kept_t = release_soa(work, release, deps, (pose_path, disp_path), frames, K, select_best, threads)
        m_t = relative_motions(theirs)
        for label, opt, gray, before in (("after", released, "bgr", False), ("before", old, "rgb", True))[
                :2 if before_too else 1]:
            if not select_best:
                opt = replace(opt, selective=False)
            if not AUTO_MASK:
                opt = replace(opt, loss=replace(opt.loss, auto_mask=False))
            ours, kept_o = orbsfm_soa(ckpt, stores, opt, gray, before)
            m_o = relative_motions(ours)
            pair = [max(rel(m_o[i, :3], m_t[i, :3]), rel(m_o[i, 3:], m_t[i, 3:])) for i in range(len(m_t))]
            out[f"select_best={select_best}"] = out.get(f"select_best={select_best}", {})
            out[f"select_best={select_best}"][label] = {
                "pose_rel_diff_per_pair": pair, "passes_kept_orbsfm": kept_o,
                "passes_kept_release": kept_t if select_best else "n/a (no selection)"}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--release", type=Path, required=True)
    ap.add_argument("--deps", type=Path, required=True)
    ap.add_argument("--work", type=Path, default=None, help="scratch folder (default: a new temporary one)")
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--parts", nargs="+", default=["orb", "loss", "step", "soa"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--soa-select", nargs="+", type=int, default=[1, 0], help="--select-best values to compare")
    ap.add_argument("--skip-before", action="store_true", help="only kitti.yaml as it is now")
    ap.add_argument("--auto-mask-off", action="store_true",
                    help="both sides without the auto-mask, whose exact ties on flat image regions round-off decides")
    ap.add_argument("--dtype", choices=["float32", "float64"], default="float32",
                    help="loss and step in float64 too: round-off apart, what remains is a difference of behaviour")
    args = ap.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    reference = Path(os.environ.get("ORBSFM_REFERENCE_DIR", REPO.parent / "shared" / "reference"))
    work = args.work or Path(tempfile.mkdtemp(prefix="orbsfm-parity-"))
    shim_release(args.release.resolve(), args.deps.resolve())
    kitti, after, before = kitti_options()
    global AUTO_MASK, DOUBLE
    DOUBLE = args.dtype == "float64"
    if args.auto_mask_off:
        AUTO_MASK = 0
        after, before = (replace(o, loss=replace(o.loss, auto_mask=False)) for o in (after, before))
    stores = prepare(work, reference, kitti)
    result: dict = {"work": str(work)}
    if "orb" in args.parts:
        result["orb"] = part_orb(stores, (after, before))
        print(json.dumps({"orb": result["orb"]}), flush=True)
    if {"loss", "step"} & set(args.parts):
        result.update(part_loss_and_step(stores, (after, before), args.batch, args.parts, args.seed, work, args.dtype))
        result["dtype"], result["auto_mask"] = args.dtype, not args.auto_mask_off
        print(json.dumps({k: result.get(k) for k in ("flips", "loss", "step")}), flush=True)
    if "soa" in args.parts:
        result["auto_mask"], result["dtype"] = not args.auto_mask_off, args.dtype
        result["soa"] = part_soa(stores, kitti, work, args.release.resolve(), args.deps.resolve(), args.seed,
                                 args.threads, args.soa_select, not args.skip_before)
        print(json.dumps({"soa": result["soa"]}), flush=True)
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
