"""``orbsfm synth ...``: render the synthetic world into native layouts."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

from orbsfm.cli.arguments import options_from, positive, progress_bar
from orbsfm.errors import InvalidValueError
from orbsfm.synth import layouts
from orbsfm.synth.effects import Effects
from orbsfm.synth.render import CONDITIONS


def run(args: argparse.Namespace) -> int:
    effects = None
    if args.layout in ("kitti-raw-drive", "kitti-odometry", "vkitti2"):
        positive(args.frames, "--frames")
        effects = options_from(args.effects, "--effects", Effects.from_mapping)
    if args.layout == "vkitti2":
        unknown = sorted(set(args.conditions) - set(CONDITIONS))
        if unknown:
            raise InvalidValueError(f"--conditions: unknown {unknown}; the synthetic world renders {list(CONDITIONS)}")
    if args.layout == "kitti-raw-calib":
        layouts.write_kitti_raw_calib(Path(args.out), args.size)
    elif args.layout == "kitti-raw-drive":
        drive = layouts.make_drive(args.seed, args.frames, effects=effects)
        with progress_bar(args.frames * len(args.cameras), f"synth {Path(args.out).name}", args.quiet) as bar:
            layouts.write_kitti_raw_drive(Path(args.out), drive, args.size, args.cameras, bar.update)
    elif args.layout == "kitti-odometry":
        drive = layouts.make_drive(args.seed, args.frames, effects=effects)
        with progress_bar(args.frames, f"synth odometry {args.sequence}", args.quiet) as bar:
            layouts.write_kitti_odometry(Path(args.root), args.sequence, drive, args.size, args.camera, bar.update)
    elif args.layout == "vkitti2":
        drive = layouts.make_drive(args.seed, args.frames, stops=False, effects=effects)
        with progress_bar(args.frames, f"synth {Path(args.out).name}", args.quiet) as bar:
            layouts.write_vkitti2_scene(Path(args.out), drive, args.conditions, args.size, bar.update)
    elif args.layout == "all":
        # imported by name: the config validator is not part of what the rendering rules run
        # (orbsfm/provenance/sources.py follows import statements), so editing it reruns nothing
        importlib.import_module("orbsfm.cli.synth_all").render_config(args.config, quiet=args.quiet)
    return 0
