"""``orbsfm info``, ``check-config``, ``export-poses`` and ``constant-velocity``: look before running."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from orbsfm.provenance.sidecars import Recording


def run(args: argparse.Namespace) -> int:
    if args.command == "check-config":
        from orbsfm.config import load_yaml, validate_config

        validate_config(load_yaml(args.config), source=args.config)
        print(f"{args.config}: valid")
        return 0
    if args.command == "export-poses":
        return _export_poses(args)
    if args.command == "constant-velocity":
        return _constant_velocity(args)
    return _info(args)


def _export_poses(args: argparse.Namespace) -> int:
    from orbsfm.errors import InputError
    from orbsfm.io.poses import write_pose_file
    from orbsfm.io.store import open_prepared

    p = open_prepared(args.store)
    if p.poses is None:
        raise InputError(Path(args.store), "store has no ground-truth poses")
    write_pose_file(args.out, p.poses, record=Recording("orbsfm export-poses", [args.store]))
    return 0


def _constant_velocity(args: argparse.Namespace) -> int:
    """The straight-line guess for a store's frames (1 m a frame; 7-DoF alignment fixes the scale)."""
    from orbsfm.core.trajectory import constant_velocity
    from orbsfm.io.poses import write_pose_file
    from orbsfm.io.store import open_prepared

    write_pose_file(args.out, constant_velocity(len(open_prepared(args.store))),
                    record=Recording("orbsfm constant-velocity", [args.store]))
    return 0


def _info(args: argparse.Namespace) -> int:
    from orbsfm.io.store import open_prepared

    for s in args.stores:
        p = open_prepared(s)
        a = p.attrs
        print(json.dumps({"store": str(Path(s)), "dataset": a["dataset"], "sequence": a["sequence"],
                          "frames": len(p), "frames_total": a["frames_total"], "size": a["size"],
                          "original_size": a["original_size"], "has_poses": a["has_poses"],
                          "K": p.K.round(4).tolist(), "created": a["provenance"]["created_utc"],
                          "git_commit": a["provenance"]["git_commit"]}))
    return 0
