"""Training learns: the synthetic default's three PoseNets, trained from scratch with
config/config.yaml's options, on routes they never saw.

What each run must get right on every unseen route (the test routes,
``orbsfm.experiments.learning.TEST_ROUTE_SEEDS``: seeds no config renders and no tuning
scored, each with a turn and a full stop): a lower ATE (7-DoF)
than the constant-velocity guess, the direction of travel (mostly straight
ahead: more than 0.6 of each step, where the degenerate solutions of short
runs travel 0.03-0.4 of it sideways or upwards), and the turn, its sign and
its size within 25 %; over the three routes, a mean ATE at most half the guess's.
One file a PoseNet (``test_learning_<posenet>.py``, marked ``learning``:
``make test-fast`` skips them), so that pytest-xdist runs them on both
workers; their stores are rendered once a session (``learning_stores`` in
conftest.py). Training on the CPU is
deterministic, so the numbers are those of ``benchmarks/learning_curve.py``
and ``benchmarks/seed_spread.py`` at the same iteration and seed
(docs/BENCHMARKS.md, "Learning in minutes"). The test trains the default's seed 0,
which passes on both of PyTorch's CPU kernel paths; seeds 1 and 2 miss on some
routes (docs/BENCHMARKS.md, "Reported once"): the test holds one seed, not the spread.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def check_a_default_run_learns(posenet: str, stores, tmp_path: Path) -> None:
    """Train ``posenet`` with the default's options from scratch; assert it learned on every unseen route."""
    import torch

    from orbsfm.experiments.learning import learning_curve
    from orbsfm.train.options import RunOptions

    default_config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    torch.set_num_threads(1)  # the thread count is part of the float path: 1, as the benchmarks
    opt = RunOptions.from_mapping({**default_config["training"]["defaults"], "posenet": posenet,
                                   "checkpoint_every": 10**9})
    (_, seconds, scores), = learning_curve(opt, stores, opt.iterations, tmp_path / posenet)
    print(json.dumps({"posenet": posenet, "iterations": opt.iterations, "train_s": round(seconds, 1),
                      "routes": [s.as_dict() for s in scores]}))
    assert len(scores) == 3
    for s in scores:
        assert s.ate_m < s.guess_ate_m, f"{posenet} on {s.name}: ATE {s.ate_m:.2f} m, the guess {s.guess_ate_m:.2f} m"
        assert s.forward > 0.6, f"{posenet} on {s.name}: travels {s.forward:.2f} straight ahead"
        assert abs(s.turn_gt_deg) > 45, f"{s.name} should turn ({s.turn_gt_deg:.0f} deg)"
        assert s.turn_deg * s.turn_gt_deg > 0, f"{posenet} on {s.name}: turn {s.turn_deg:+.0f} vs {s.turn_gt_deg:+.0f}"
        assert s.turn_error <= 0.25, f"{posenet} on {s.name}: turn {s.turn_deg:+.0f} vs {s.turn_gt_deg:+.0f}"
    # the goal for the mean: seed 0 meets it on both kernel paths (0.22-0.43 measured, BENCHMARKS)
    mean = sum(s.ate_ratio for s in scores) / len(scores)
    assert mean <= 0.5, f"{posenet}: mean ATE / guess {mean:.2f} over the test routes"
