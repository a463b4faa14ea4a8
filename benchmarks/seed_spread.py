"""How much a training run's outcome depends on its seed: unseen-route scores over several seeds.

    .venv/bin/python benchmarks/seed_spread.py [--posenets baseline concat attention] [--seeds 0 1 2]
        [--variant NAME KEY=VALUE ...] [--jobs 2] [--effects JSON] [--routes validation|test]

Renders the default's training drives and the three unseen routes once
(orbsfm.experiments.learning, as the learning test does), then trains every
(variant, PoseNet, seed) from scratch with config/config.yaml's training
defaults, ``--jobs`` single-threaded runs at a time, and scores the last
weights on the unseen routes. A variant overrides defaults (``--variant cosine
lr_schedule=cosine``); "default" is run too unless ``--no-default``. Prints one JSON line a run,
then per variant and PoseNet the mean and worst ATE / guess over seeds and
routes, how many routes beat the guess, the worst turn error and the lowest
direction of travel (below 0: a model that learned to drive backwards, which a
7-DoF alignment can still rotate onto the truth).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import shutil
import tempfile
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def _train_and_score(job: tuple[str, dict, object, str]) -> dict:
    import torch

    from orbsfm.experiments.learning import learning_curve
    from orbsfm.train.options import RunOptions

    torch.set_num_threads(1)
    variant, values, stores, out = job
    opt = RunOptions.from_mapping(values)
    _, seconds, scores = list(learning_curve(opt, stores, opt.iterations, Path(out)))[-1]
    return {"variant": variant, "posenet": opt.posenet, "seed": opt.seed, "train_s": round(seconds, 1),
            "routes": [s.as_dict() for s in scores]}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--posenets", nargs="+", default=["baseline", "concat", "attention"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--variant", nargs="+", action="append", default=[], metavar="NAME KEY=VALUE",
                    help="a named set of overrides of the training defaults (values parsed as YAML)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-default", action="store_true", help="run only the named variants")
    ap.add_argument("--routes", choices=("validation", "test"), default="validation",
                    help="score on the validation routes (tune here) or the test routes (report once)")
    ap.add_argument("--effects", default=None, metavar="JSON",
                    help="synthetic.effects for the rendered drives and routes (orbsfm/synth/effects.py)")
    args = ap.parse_args()

    from orbsfm.experiments.learning import ROUTE_SEEDS, build_stores

    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    if args.effects is not None:
        config["synthetic"]["effects"] = json.loads(args.effects)
    variants = {} if args.no_default else {"default": {}}
    for name, *items in args.variant:
        variants[name] = {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in items)}
    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-seeds-"))
    try:
        stores = build_stores(tmp, config, ROUTE_SEEDS[args.routes], base_dir=REPO)
        jobs = [(name, {**config["training"]["defaults"], **over, "posenet": posenet, "seed": seed,
                        "checkpoint_every": 10**9}, stores, str(tmp / f"{name}-{posenet}-{seed}"))
                for name, over in variants.items() for posenet in args.posenets for seed in args.seeds]
        results = []
        with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
            for result in pool.imap_unordered(_train_and_score, jobs):
                print(json.dumps(result), flush=True)
                results.append(result)
    finally:
        shutil.rmtree(tmp)
    for name in variants:
        for posenet in args.posenets:
            routes = [r for res in results if (res["variant"], res["posenet"]) == (name, posenet)
                      for r in res["routes"]]
            ratios = [r["ate_ratio"] for r in routes]
            print(json.dumps({"variant": name, "posenet": posenet, "runs": len(routes) // 3,
                              "mean_ate_ratio": round(sum(ratios) / len(ratios), 3),
                              "worst_ate_ratio": max(ratios), "beat_guess": f"{sum(x < 1 for x in ratios)}/{len(ratios)}",
                              "worst_turn_error": max(r["turn_error"] for r in routes),
                              "min_forward": min(r["forward"] for r in routes)}), flush=True)


if __name__ == "__main__":
    main()
