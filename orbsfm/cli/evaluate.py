"""``orbsfm evaluate``: KITTI odometry metrics of one predicted trajectory."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from orbsfm.cli.arguments import positive
from orbsfm.errors import InputError
from orbsfm.evaluate.metrics import evaluate
from orbsfm.io.atomic import write_text
from orbsfm.provenance.sidecars import Recording
from orbsfm.io.poses import read_pose_file


def run(args: argparse.Namespace) -> int:
    positive(args.lengths, "--lengths")
    gt = read_pose_file(args.gt)
    pred = read_pose_file(args.pred)
    if pred.frames[-1] >= len(gt):
        raise InputError(pred.path, f"{'frame ' + str(pred.frames[-1]) if pred.columns == 13 else str(len(pred)) + ' poses'}"
                                    f" beyond the ground truth {gt.path} ({len(gt)} poses)")
    if pred.columns == 12 and len(pred) < len(gt) and not args.allow_missing:
        raise InputError(pred.path, f"{len(pred)} poses, but the ground truth {gt.path} has {len(gt)} "
                                    "(for a prediction of some frames only, write 13 columns, frame index first)")
    res = evaluate(gt.poses, pred.poses, pred.frames, args.align, args.precision, tuple(args.lengths))
    record = {"gt": str(gt.path), "pred": str(pred.path), **res.to_dict()}
    inputs = [args.pred, args.gt]
    if args.store:
        split = _dynamic_split(res, args.store, len(gt))
        if split is not None:
            record["dynamic_split"] = split
            inputs.append(args.store)
    record = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in record.items()}
    made_from = Recording("orbsfm evaluate", inputs)
    if args.segments:
        write_text(Path(args.segments), res.per_segment.to_text(), made_from)
    if args.out:
        write_text(Path(args.out), json.dumps(record, indent=2) + "\n", made_from)
    if args.json:
        print(json.dumps(record))
    else:
        print(_table(record))
    return 0


DYNAMIC_SHARE = 0.005  # a frame "with moving vehicles": at least 0.5 % of its pixels on them


def _dynamic_split(res, store_path: str, n_gt: int) -> dict | None:
    """The RPE of pairs starting at a frame with moving vehicles and of the others (None: the
    store marks none); the store's frame ids are the ground truth's frame numbers."""
    from orbsfm.io.store import open_prepared

    store = open_prepared(store_path)
    if store.dynamic_fraction is None:
        return None
    if int(store.frame_ids.max()) >= n_gt:
        raise InputError(store_path, f"frame ids up to {int(store.frame_ids.max())}, the ground truth has {n_gt} poses")
    flagged = np.zeros(n_gt, bool)
    flagged[store.frame_ids] = store.dynamic_fraction >= DYNAMIC_SHARE
    return {"share_threshold": DYNAMIC_SHARE, **res.rpe_split(flagged)}


def _table(r: dict) -> str:
    def fmt(v, unit=""):
        return "n/a" if v is None else f"{v:.4f}{unit}"

    lines = [f"{r['pred']} vs {r['gt']}  (align {r['align']}, {r['precision']} precision, {r['frames']} frames)",
             f"  ATE          {fmt(r['ate_m'], ' m')}",
             f"  Trans. err.  {fmt(r['t_err_pct'], ' %')}",
             f"  Rot. err.    {fmt(r['r_err_deg_per_100m'], ' deg/100m')}",
             f"  RPE trans.   {fmt(r['rpe_trans_m'], ' m')}",
             f"  RPE rot.     {fmt(r['rpe_rot_deg'], ' deg')}",
             f"  Turn         {r['turn_deg']:+.2f} deg predicted, {r['turn_gt_deg']:+.2f} deg true"
             f"  (error {fmt(r['turn_error_pct'], ' %')})",
             f"  segments     {r['segments']}" + (f"  ({r['segment_note']})" if r["segment_note"] else "")]
    return "\n".join(lines)
