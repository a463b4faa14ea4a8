"""``orbsfm prepare ...`` and ``orbsfm manifest``."""

from __future__ import annotations

import argparse

from orbsfm.core.splits import moving_frames
from orbsfm.io import kitti_odometry, kitti_raw, vkitti2
from orbsfm.provenance.sidecars import Recording
from orbsfm.prepare.stage import prepare_sequence


def run(args: argparse.Namespace) -> int:
    if args.command == "manifest":
        return _manifest(args)
    keep, selection = None, None
    if args.dataset == "kitti-raw":
        source = kitti_raw.read_drive(args.root, args.drive, args.camera)
        if args.static_frames:
            static = kitti_raw.read_static_frames(args.static_frames).get(args.drive, set())
            keep = [i for i, f in enumerate(source.frame_ids) if f not in static]
            selection = {"rule": "static_frame_list", "list": args.static_frames}
        else:
            assert source.speed is not None
            keep = moving_frames(source.speed, source.timestamps, args.min_speed)
            selection = {"rule": "oxts_speed", "min_speed_mps": args.min_speed}
    elif args.dataset == "kitti-odometry":
        source = kitti_odometry.read_sequence(args.root, args.sequence, args.camera)
    else:
        source = vkitti2.read_scene(args.root, args.scene, args.condition, args.camera)
    raw = [p for _, p in sorted(source.sources.items()) if p]  # hashed once, here: the stores' sidecars keep them
    res = prepare_sequence(source, args.out, args.size, keep=keep, interpolation=args.interpolation,
                           compression=args.compression, selection=selection, progress=not args.quiet,
                           record=Recording(f"orbsfm prepare {args.dataset}", raw))
    print(f"{res.store}: {res.frames_kept} of {res.frames_total} frames, "
          f"{res.original_size[0]}x{res.original_size[1]} -> {res.size[0]}x{res.size[1]}")
    return 0


def _manifest(args: argparse.Namespace) -> int:
    from orbsfm.io.store import open_prepared
    from orbsfm.prepare.manifest import build_manifest, read_drive_list, read_odometry_mapping, write_manifest

    manifest = build_manifest(args.drives, args.cameras, read_drive_list(args.test_scenes),
                              args.val_fraction, args.seed, read_odometry_mapping(args.mapping))
    stores = {}
    for s in args.stores:
        p = open_prepared(s)
        stores[p.attrs["sequence"]] = {"path": str(s), "frames": len(p),
                                       "frames_total": p.attrs["frames_total"]}
    write_manifest(args.out, manifest, stores)
    print(f"{args.out}: {len(manifest['train'])} train and {len(manifest['val'])} val stores, "
          f"{len(manifest['excluded_test_drives'])} test drives excluded")
    return 0
