"""``orbsfm infer`` and ``orbsfm adapt``: one trained run on one test sequence.

Both write a KITTI pose file (first line identity, one line per frame) and an
HDF5 record of the per-frame outputs; ``adapt`` adds, per snippet, the loss of
every pass and which one was selected, and writes the adapted weights to their
own file (the trained checkpoint is only read).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from orbsfm.cli.arguments import options_from
from orbsfm.data.snippets import SnippetDataset
from orbsfm.errors import InputError
from orbsfm.infer.trajectory import Prediction, load_networks
from orbsfm.io.atomic import atomic_path
from orbsfm.provenance.sidecars import Recording
from orbsfm.io.poses import write_pose_file
from orbsfm.io.store import open_prepared
from orbsfm.models.build import pick_device


def _write_record(path: Path, pred: Prediction, attrs: dict, groups: dict[str, dict[str, np.ndarray]],
                  record: Recording) -> None:
    import h5py

    from orbsfm.provenance.versions import provenance

    with atomic_path(path, record) as tmp, h5py.File(tmp, "w") as f:
        for name, value in (("vectors", pred.vectors), ("relative", pred.relative), ("poses", pred.poses)):
            f.create_dataset(name, data=value)
        for gname, data in groups.items():
            g = f.create_group(gname)
            for name, value in data.items():
                g.create_dataset(name, data=value)
        for k, v in attrs.items():
            f.attrs[k] = v if isinstance(v, (int, float, str)) else json.dumps(v)
        f.attrs["provenance"] = json.dumps(provenance(attrs["stage"], {}, {}), default=str)


def run(args: argparse.Namespace) -> int:
    import torch

    from orbsfm.core.trajectory import chain
    from orbsfm.models.geometry import pose_vec2mat, to_homogeneous

    if args.threads:
        torch.set_num_threads(args.threads)
    if args.command == "adapt":  # the options first: a bad one fails before any file is read
        from orbsfm.adapt.soa import SoaOptions

        opt = options_from(args.options, "--options", SoaOptions.from_mapping)
    device = pick_device(args.device)
    depth_net, pose_net, train_opt = load_networks(args.checkpoint, device)
    store = open_prepared(args.store)
    if train_opt.uses_orb and not args.orb:
        raise InputError(Path(args.checkpoint), f"its PoseNet ({train_opt.posenet}) needs ORB: pass --orb")
    orb = [args.orb] if train_opt.uses_orb else None
    dense = train_opt.densify.__dict__
    attrs = {"stage": args.command, "checkpoint": str(args.checkpoint), "store": str(args.store),
             "orb": args.orb or "", "posenet": train_opt.posenet, "frames": len(store),
             "frame_ids": store.frame_ids.tolist()}
    groups: dict[str, dict[str, np.ndarray]] = {}
    record = Recording(f"orbsfm {args.command}", [args.checkpoint, args.store, *([args.orb] if orb else [])])
    if args.command == "infer":
        from orbsfm.infer.trajectory import predict_trajectory

        pred = predict_trajectory(pose_net, SnippetDataset([args.store], orb, length=2), device=device,
                                  batch_size=args.batch_size, densify_options=dense, progress=not args.quiet,
                                  full=True)
        attrs["adapt_id"] = "none"
    else:
        from orbsfm.adapt.soa import adapt_sequence
        from orbsfm.train.checkpoint import save_checkpoint

        if len(store) < opt.snippet_length:
            raise InputError(Path(args.store), f"{len(store)} frames, fewer than a {opt.snippet_length}-frame snippet")
        vec, rec = adapt_sequence(depth_net, pose_net, SnippetDataset([args.store], orb, length=opt.snippet_length),
                                  opt, device=device, densify_options=dense, progress=not args.quiet)
        rel = to_homogeneous(pose_vec2mat(torch.from_numpy(vec))).numpy()
        pred = Prediction(vec, rel, chain(rel))
        groups["soa"] = {"losses": rec.losses, "update_losses": rec.update_losses, "selected": rec.selected,
                         "adapted": rec.adapted}
        attrs.update(adapt_id=opt.adapt_id, soa_options=opt.to_dict())
        if args.adapted_checkpoint:
            save_checkpoint(args.adapted_checkpoint, {"depth_net": depth_net.state_dict(),
                                                      "pose_net": pose_net.state_dict(),
                                                      "options": train_opt.to_dict(), "soa_options": opt.to_dict(),
                                                      "adapted_from": str(args.checkpoint), "sequence": str(args.store)},
                            record)
        n = len(rec.selected)
        kept = rec.selected[rec.adapted]
        print(f"{args.out}: SOA on {int(rec.adapted.sum())} of {n} pairs; pass kept per snippet: "
              + ", ".join(f"{i}: {int((kept == i).sum())}" for i in sorted(set(kept.tolist()))))
    if args.record:
        _write_record(Path(args.record), pred, attrs, groups, record)
    write_pose_file(args.out, pred.poses, record=record)
    return 0
