"""Training step time on the CPU and the share spent waiting for data; overfitting one snippet.

    .venv/bin/python benchmarks/bench_train.py [--threads 2]

1. The synthetic default (128x64, its ORB values, batch 4, DepthNet-18, attention PoseNet)
   and the paper's setting (832x256, batch 4, DepthNet-50, attention PoseNet):
   a few Trainer steps from real stores, with DataLoader workers; reports
   seconds a step and the share of wall time the loop waited for a batch.
2. Overfitting one snippet (baseline PoseNet, DepthNet-18, 128x64, Adam 1e-4):
   photometric loss before and after 200 steps.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--paper-steps", type=int, default=2, help="0 skips the 832x256 measurement")
    args = ap.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-bench-train-"))
    res: dict = {"threads": args.threads, "torch": torch.__version__, "cpus": os.cpu_count()}
    try:
        layouts.write_kitti_odometry(tmp / "raw", "00", layouts.make_drive(7, 20))
        src = read_sequence(tmp / "raw", "00", 2)
        demo_orb = OrbParams(nlevels=3, edge_threshold=8, patch_size=15)  # config/config.yaml
        for label, size, depth, steps, orb_params in (("synthetic_128x64", (128, 64), 18, args.steps, demo_orb),
                                                      ("paper_832x256", (832, 256), 50, args.paper_steps, OrbParams())):
            if steps < 1:
                continue
            p, o = tmp / f"{label}.zarr", tmp / f"{label}_orb.zarr"
            prepare_sequence(src, p, size, progress=False)
            extract_sequence(p, o, orb_params, progress=False)
            opt = RunOptions.from_mapping(dict(posenet="attention", depth_encoder=depth, iterations=steps + 1,
                                               batch_size=4, num_workers=2, checkpoint_every=10_000))
            out = tmp / f"m_{label}"
            t = Trainer(opt, SnippetDataset([p], [o]), None, out, device="cpu")
            t.train(progress=False)
            rows = list(csv.DictReader((out / "log.csv").open()))[1:]  # step 1 includes warm-up
            elapsed = float(rows[-1]["elapsed_s"]) - float(rows[0]["elapsed_s"])
            waited = float(rows[-1]["data_wait_s"]) - float(rows[0]["data_wait_s"])
            res[label] = {"s_per_step": round(elapsed / (len(rows) - 1), 2),
                          "data_wait_share": round(waited / elapsed, 4), "steps_timed": len(rows) - 1}

        # overfit one snippet
        prepare_sequence(src, tmp / "tiny.zarr", (128, 64), progress=False)
        one = torch.utils.data.Subset(SnippetDataset([tmp / "tiny.zarr"]), [0])
        opt = RunOptions.from_mapping(dict(posenet="baseline", depth_encoder=18, iterations=200, batch_size=1,
                                           num_workers=0, flip=False, checkpoint_every=10_000))
        t = Trainer(opt, one, None, tmp / "overfit", device="cpu")
        batch = torch.utils.data.default_collate([one[0]])
        with torch.no_grad():
            before = float(t.compute_losses(t.process_batch(batch, None))["photometric"])
        t0 = time.perf_counter()
        t.train(progress=False)
        with torch.no_grad():
            after = float(t.compute_losses(t.process_batch(batch, None))["photometric"])
        res["overfit_one_snippet"] = {"photometric_before": round(before, 4), "after_200_steps": round(after, 4),
                                      "ratio": round(after / before, 3),
                                      "s_per_step": round((time.perf_counter() - t0) / 200, 3)}
        print(json.dumps(res, indent=2))
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
