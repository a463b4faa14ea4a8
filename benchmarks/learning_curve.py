"""Learning curve of one PoseNet under the synthetic default: unseen-route scores every few iterations.

    .venv/bin/python benchmarks/learning_curve.py [--posenet baseline] [--steps 400] [--every 50]
        [--threads 1] [--set key=value ...] [--effects JSON]

Renders the default's training drives and three odometry routes with seeds the
config does not use (orbsfm.experiments.learning, the same code as the learning test)
in a temporary folder, then trains from scratch with config/config.yaml's
training defaults (``--set`` overrides one, e.g. ``--set lr=3e-4`` or
``--set pose_mirror=false``). Every ``--every`` iterations it prints one JSON
line: iteration, training seconds, and per route the ATE (7-DoF) beside the
constant-velocity guess, the predicted and true total turn, and the predicted
direction of travel (z = straight ahead). ``--effects`` renders the drives and
routes with these ``synthetic.effects`` (orbsfm/synth/effects.py), as
``seed_spread.py --effects`` does.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--posenet", default="baseline")
    ap.add_argument("--steps", type=int, default=None, help="iterations (default: the config's)")
    ap.add_argument("--every", type=int, default=50)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a training default (value parsed as YAML)")
    ap.add_argument("--effects", default=None, metavar="JSON",
                    help="synthetic.effects for the rendered drives and routes (orbsfm/synth/effects.py)")
    args = ap.parse_args()

    import torch

    from orbsfm.experiments.learning import VALIDATION_ROUTE_SEEDS, build_stores, learning_curve
    from orbsfm.train.options import RunOptions

    torch.set_num_threads(args.threads)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    if args.effects is not None:
        config["synthetic"]["effects"] = json.loads(args.effects)
    values = {**config["training"]["defaults"], "posenet": args.posenet, "checkpoint_every": 10**9}
    for item in args.set:
        key, _, value = item.partition("=")
        values[key] = yaml.safe_load(value)
    if args.steps:
        values["iterations"] = args.steps
    opt = RunOptions.from_mapping(values)
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-curve-"))
    try:
        stores = build_stores(tmp, config, VALIDATION_ROUTE_SEEDS, base_dir=REPO)  # tuning: never the test routes
        for it, seconds, scores in learning_curve(opt, stores, args.every, tmp / "run"):
            ratios = [s.ate_ratio for s in scores]
            print(json.dumps({"posenet": args.posenet, "iteration": it, "train_s": round(seconds, 1),
                              "mean_ate_ratio": round(sum(ratios) / len(ratios), 3),
                              "max_turn_error": round(max(s.turn_error for s in scores), 3),
                              "routes": [s.as_dict() for s in scores]}), flush=True)
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
