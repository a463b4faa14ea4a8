"""Training step time of the synthetic default against the previous default, per PoseNet.

    make demo   # (or any run that leaves prepared/kitti_raw and its ORB cache)
    .venv/bin/python benchmarks/bench_step.py [--threads 1] [--steps 10]

Both settings train on the same stores in the same process, one thread:
- "old": full-width ResNet-18 DepthNet and PoseNet, single-scale loss (the
  default before issue 12);
- "new": config/config.yaml's training defaults (quarter width, 4 loss
  scales, mirror-equivariant antisymmetric PoseNet).
Prints seconds a step (median over ``--steps`` after 2 warm-up steps) and the ratio.

``--first-conv``: instead, the new default's ORB PoseNets with their first
convolution over the keypoints only (SparseInputConv2d, as trained) against
the same weights through the dense convolution.

``--knobs``: instead, what each cheaper setting of one training option would save:
the default's step against the default with that one option changed (``KNOBS``),
per PoseNet, all trainers built first and then stepped in turn, two steps each a
round, so that the VM's drift falls on every setting alike; the process's CPU time
a step (``time.process_time``), medians. ``--prepared``/``--orb`` read other stores:
every ``*.zarr`` in the folder trains, so give ``orbsfm.experiments.learning.build_stores``'
drive stores without its ``route_*`` ones.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def step_times(options: dict, prepared: list[Path], orb: list[Path], steps: int,
               dense_first_conv: bool = False) -> list[float]:
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.models.encoders import SparseInputConv2d
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    opt = RunOptions.from_mapping({**options, "iterations": 10**6, "checkpoint_every": 10**9, "num_workers": 0})
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(opt, SnippetDataset(prepared, orb if opt.uses_orb else None), None, tmp, device="cpu")
        if dense_first_conv:  # the same arithmetic through nn.Conv2d's dense path
            for module in trainer.pose_net.modules():
                if isinstance(module, SparseInputConv2d):
                    module.max_density = -1.0
        batches = list(trainer._loader(0, steps + 2))
        times = []
        for i, batch in enumerate(batches):
            t0 = time.perf_counter()
            trainer.step(batch)
            trainer.iteration += 1
            if i >= 2:
                times.append(time.perf_counter() - t0)
    return times


KNOBS = {"pose_width=0.125": {"pose_width": 0.125}, "depth_width=0.125": {"depth_width": 0.125},
         "batch_size=3": {"batch_size": 3}, "loss_scales=3": {"loss_scales": 3},
         "pose_mirror=false": {"pose_mirror": False}}


def knob_step_cpu(options: dict, prepared: list[Path], orb: list[Path], rounds: int) -> dict[str, float]:
    """Median CPU seconds a step of ``options`` and of each of ``KNOBS`` over it (see the module's text)."""
    import time

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    settings = {"default": {}, **KNOBS}
    trainers, tmp = {}, tempfile.TemporaryDirectory()
    with tmp:
        for name, knob in settings.items():
            opt = RunOptions.from_mapping({**options, **knob, "iterations": 10**6, "checkpoint_every": 10**9,
                                           "num_workers": 0})
            trainer = Trainer(opt, SnippetDataset(prepared, orb if opt.uses_orb else None), None,
                              Path(tmp.name) / name, device="cpu")
            trainer.iteration = opt.antisymmetric_ramp[1]  # past the ramp: the exactly antisymmetric network
            trainers[name] = (trainer, list(trainer._loader(trainer.iteration, trainer.iteration + 2 * (rounds + 1))))
        cpu: dict[str, list[float]] = {name: [] for name in settings}
        for r in range(rounds + 1):  # round 0 warms up
            for name, (trainer, batches) in trainers.items():
                for batch in batches[2 * r: 2 * r + 2]:
                    c0 = time.process_time()
                    trainer.step(batch)
                    trainer.iteration += 1
                    if r:
                        cpu[name].append(time.process_time() - c0)
    return {name: statistics.median(v) for name, v in cpu.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--first-conv", action="store_true", help="sparse against dense first conv of the ORB PoseNets")
    ap.add_argument("--knobs", action="store_true", help="the default against each of KNOBS, CPU time a step")
    ap.add_argument("--rounds", type=int, default=7, help="--knobs: measured rounds of two steps a setting")
    ap.add_argument("--prepared", type=Path, default=None, help="folder of prepared training stores")
    ap.add_argument("--orb", type=Path, default=None, help="folder of their ORB stores (the same names)")
    ap.add_argument("--posenets", nargs="+", default=["baseline", "concat", "attention"])
    args = ap.parse_args()

    import torch

    from orbsfm.orb.params import OrbParams, orb_id

    torch.set_num_threads(args.threads)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    folder = args.prepared or REPO / "prepared" / "kitti_raw"
    prepared = sorted(folder.glob("*.zarr"))
    oid = orb_id(OrbParams.from_mapping(config["orb"]))
    orb = [(args.orb or REPO / "orb" / oid / "kitti_raw") / p.name for p in prepared]
    if not prepared or not all(o.exists() for o in orb):
        raise SystemExit(f"no prepared stores with their ORB cache under {folder}: run `make demo` first, "
                         "or name them with --prepared and --orb")
    new = config["training"]["defaults"]
    if args.knobs:
        for posenet in args.posenets:
            cpu = knob_step_cpu({**new, "posenet": posenet}, prepared, orb, args.rounds)
            base = cpu.pop("default")
            print(json.dumps({"posenet": posenet, "default_cpu_s_per_step": round(base, 3),
                              **{f"{k} (x the default)": round(v / base, 2) for k, v in cpu.items()}}), flush=True)
        return
    old = {"depth_encoder": 18, "batch_size": new["batch_size"], "lr": 1e-4, "seed": 0}
    if args.first_conv:
        for posenet in ("concat", "attention"):
            run = {**new, "posenet": posenet}
            t_dense = statistics.median(step_times(run, prepared, orb, args.steps, dense_first_conv=True))
            t_sparse = statistics.median(step_times(run, prepared, orb, args.steps))
            print(json.dumps({"posenet": posenet, "threads": args.threads, "dense_s_per_step": round(t_dense, 3),
                              "sparse_s_per_step": round(t_sparse, 3), "speed_up": round(t_dense / t_sparse, 2)}),
                  flush=True)
        return
    for posenet in ("baseline", "concat", "attention"):
        t_old = statistics.median(step_times({**old, "posenet": posenet}, prepared, orb, args.steps))
        t_new = statistics.median(step_times({**new, "posenet": posenet}, prepared, orb, args.steps))
        print(json.dumps({"posenet": posenet, "threads": args.threads, "old_s_per_step": round(t_old, 3),
                          "new_s_per_step": round(t_new, 3), "speed_up": round(t_old / t_new, 2)}), flush=True)


if __name__ == "__main__":
    main()
