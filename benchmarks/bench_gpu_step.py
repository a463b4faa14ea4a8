"""Training step time and peak memory on a GPU at the paper's setting.

    .venv/bin/python benchmarks/bench_gpu_step.py [--steps 20]

832x256, batch 4, attention PoseNet + ResNet-50 DepthNet, Adam, from real
stores (a rendered 40-frame synthetic odometry sequence, paper ORB values),
fp32 and mixed precision (autocast + GradScaler), in the same process. Prints
one JSON object: seconds a step (after 3 warm-up steps, CUDA-synchronised),
peak allocated memory, and the share of wall time spent waiting for data.
Exits with a message when no CUDA device is present.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=3)
    args = ap.parse_args()

    import torch

    if not torch.cuda.is_available():
        sys.exit("bench_gpu_step: no CUDA device; nothing measured")
    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.io.kitti_odometry import read_sequence
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence
    from orbsfm.synth import layouts
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    tmp = Path(tempfile.mkdtemp(prefix="orbsfm-bench-gpu-"))
    res: dict = {"device": torch.cuda.get_device_name(0), "torch": torch.__version__}
    try:
        layouts.write_kitti_odometry(tmp / "raw", "00", layouts.make_drive(7, 40))
        p, o = tmp / "00.zarr", tmp / "00_orb.zarr"
        prepare_sequence(read_sequence(tmp / "raw", "00", 2), p, (832, 256), progress=False)
        extract_sequence(p, o, OrbParams(), progress=False)
        for amp in (False, True):
            opt = RunOptions.from_mapping(dict(posenet="attention", depth_encoder=50, batch_size=4, amp=amp,
                                               iterations=args.warmup + args.steps, num_workers=4,
                                               checkpoint_every=10**9))
            trainer = Trainer(opt, SnippetDataset([p], [o]), None, tmp / f"run_amp{int(amp)}", device="cuda")
            trainer.train(stop_at=args.warmup, progress=False)
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
            t0 = time.perf_counter()
            trainer.train(progress=False)
            torch.cuda.synchronize()
            wall = time.perf_counter() - t0
            rows = list(csv.DictReader((tmp / f"run_amp{int(amp)}" / "log.csv").open()))[args.warmup:]
            waited = float(rows[-1]["data_wait_s"])  # cumulative within the second train() call
            res["amp" if amp else "fp32"] = {"s_per_step": round(wall / args.steps, 4),
                                             "peak_memory_gib": round(torch.cuda.max_memory_allocated() / 2**30, 2),
                                             "data_wait_share": round(waited / wall, 4)}
        res["amp_speedup"] = round(res["fp32"]["s_per_step"] / res["amp"]["s_per_step"], 2)
        print(json.dumps(res, indent=2))
    finally:
        shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
