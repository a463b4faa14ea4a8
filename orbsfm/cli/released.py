"""``orbsfm import-checkpoint``: the authors' released weights as an orbsfm run (models/{run}/)."""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from orbsfm.io.atomic import write_text
from orbsfm.provenance.sidecars import Recording
from orbsfm.models.released import import_released
from orbsfm.provenance.hashing import content_hash
from orbsfm.train.checkpoint import save_checkpoint
from orbsfm.train.options import RELEASED_TRAINING, RunOptions


def run(args: argparse.Namespace) -> int:
    depth_net, pose_net = import_released(args.pose, args.disp, args.posenet, args.depth_encoder)
    # the released weights saw the released densification (orbsfm.orb.dense): keypoint flag 1/255,
    # truncated coordinates, the last keypoint winning a pixel; inference and SOA read these options.
    # The released structure (one squeeze conv) and training behaviours, so that a run resumed or
    # fine-tuned from these weights trains as the release would.
    options = RunOptions(posenet=args.posenet, depth_encoder=args.depth_encoder, iterations=1, seed=0,
                         **RELEASED_TRAINING)
    out = Path(args.out)
    state = {"depth_net": depth_net.state_dict(), "pose_net": pose_net.state_dict(), "optimizer": {},
             "scaler": {}, "iteration": 0, "best_val": float("nan"), "options": options.to_dict()}
    record = Recording("orbsfm import-checkpoint", [args.pose, args.disp])
    for name in ("checkpoint_best.pt", "checkpoint_latest.pt"):
        save_checkpoint(out / name, state, record)
    # the provenance chain reads config.yaml beside the checkpoint: here it names the released files
    config = {"options": options.to_dict(), "imported": {
        "pose": {"path": str(args.pose), "sha256": content_hash(args.pose)},
        "disp": {"path": str(args.disp), "sha256": content_hash(args.disp)},
        "note": "released ORB-SfMLearner weights renamed by orbsfm.models.released; not trained here"}}
    write_text(out / "config.yaml", yaml.safe_dump(config, sort_keys=False), record)
    print(f"{out}: released {args.posenet} PoseNet and ResNet-{args.depth_encoder} DispNet imported")
    return 0
