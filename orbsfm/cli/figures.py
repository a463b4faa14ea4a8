"""``orbsfm plot-trajectories`` and ``orbsfm plot-attention``: the paper's figures."""

from __future__ import annotations

import argparse
import json

from orbsfm.errors import InputError


def run(args: argparse.Namespace) -> int:
    return _attention(args) if args.command == "plot-attention" else _trajectories(args)


def _trajectories(args: argparse.Namespace) -> int:
    from orbsfm.figures.trajectories import plot_trajectories
    from orbsfm.io.poses import read_pose_file

    gt = read_pose_file(args.gt)
    preds = {}
    for item in args.pred:
        label, sep, path = item.partition("=")
        if not sep:
            raise InputError(item, "--pred takes LABEL=PATH")
        p = read_pose_file(path)
        if len(p) != len(gt):
            raise InputError(path, f"{len(p)} poses, but the ground truth {gt.path} has {len(gt)}")
        preds[label] = p.poses
    ates = plot_trajectories(gt.poses, preds, args.out, align_mode=args.align, title=args.title)
    print(json.dumps({"figure": args.out, "ate_m": ates}))
    return 0


def _attention(args: argparse.Namespace) -> int:
    import torch

    from orbsfm.figures.attention import plot_attention
    from orbsfm.infer.trajectory import load_networks

    if args.threads:
        torch.set_num_threads(args.threads)
    _, pose_net, opt = load_networks(args.checkpoint)
    if opt.posenet != "attention":
        raise InputError(args.checkpoint, f"PoseNet is {opt.posenet!r}; attention figures need 'attention'")
    found = plot_attention(pose_net, args.store, args.orb, args.frames, args.intervals, args.out,
                           title=args.title, densify_options=opt.densify.__dict__)
    print(json.dumps({"figure": args.out, **found}))
    return 0
