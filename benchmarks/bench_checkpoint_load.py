"""What the checkpoint reader's CRC-32 check costs: orbsfm's load_checkpoint against a bare
torch.load of the same file; and what saving through a file object costs against the atomic
writer's former torch.save to the temporary's path, and against a bare torch.save.

    .venv/bin/python benchmarks/bench_checkpoint_load.py [--megabytes 200] [--repeats 5]

One state dict of float32 tensors of the given total size (a ResNet-50 DepthNet with
Adam's two moments is about 400 MB), written once to a temporary folder on the local
disk, read warm from the page cache; medians of the repeats, one thread.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")


def _median(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--megabytes", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    import torch

    from orbsfm.io.atomic import atomic_path
    from orbsfm.train.checkpoint import load_checkpoint, save_checkpoint

    def former(path):  # save_checkpoint until issue 23
        with atomic_path(path) as tmp:
            torch.save(state, tmp)

    torch.set_num_threads(1)
    n = args.megabytes * 2**20 // 4 // 50
    state = {"net": {f"w{i}": torch.randn(n) for i in range(50)}, "iteration": 1}
    with tempfile.TemporaryDirectory() as tmp:
        bare, ours = Path(tmp) / "bare.pt", Path(tmp) / "ours.pt"
        t_save_bare = _median(lambda: torch.save(state, bare), args.repeats)
        t_save_ours = _median(lambda: save_checkpoint(ours, state), args.repeats)
        t_save_former = _median(lambda: former(Path(tmp) / "former.pt"), args.repeats)
        t_load_bare = _median(lambda: torch.load(bare, map_location="cpu", weights_only=True), args.repeats)
        t_load_ours = _median(lambda: load_checkpoint(ours), args.repeats)
    print(f"{platform.processor() or platform.machine()}, {args.megabytes} MB, medians of {args.repeats}")
    print(f"save: torch.save to a path {t_save_bare:.3f} s; atomic, torch.save to the temporary (former) "
          f"{t_save_former:.3f} s; save_checkpoint (atomic, to a file object) {t_save_ours:.3f} s: "
          f"{t_save_ours / t_save_former:.2f}x the former")
    print(f"load: torch.load {t_load_bare:.3f} s, load_checkpoint (CRC-32 check + torch.load) "
          f"{t_load_ours:.3f} s: {t_load_ours / t_load_bare:.2f}x")


if __name__ == "__main__":
    main()
