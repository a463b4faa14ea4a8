"""``orbsfm orb``: the sparse ORB cache of one prepared store."""

from __future__ import annotations

import argparse

from orbsfm.errors import ConfigError
from orbsfm.provenance.sidecars import Recording
from orbsfm.orb.extract import extract_sequence
from orbsfm.orb.params import OrbParams, orb_id


def run(args: argparse.Namespace) -> int:
    import cv2

    cv2.setNumThreads(args.threads)
    params = OrbParams(nfeatures=args.nfeatures, scale_factor=args.scale_factor, nlevels=args.nlevels,
                       edge_threshold=args.edge_threshold, first_level=args.first_level, wta_k=args.wta_k,
                       score_type=args.score_type, patch_size=args.patch_size,
                       fast_threshold=args.fast_threshold, gray=args.gray)
    if args.orb_id and args.orb_id != orb_id(params):
        raise ConfigError(f"--orb-id {args.orb_id} does not match the parameters given (they hash to {orb_id(params)})")
    summary = extract_sequence(args.store, args.out, params, progress=not args.quiet,
                               record=Recording("orbsfm orb", [args.store]))
    print(f"{args.out}: {summary['frames']} frames, {summary['mean_keypoints']:.0f} keypoints a frame "
          f"(min {summary['min_keypoints']})")
    return 0
