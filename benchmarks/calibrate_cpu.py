"""How fast this machine is, to set a test-suite time beside another VM's: one number a pass.

    .venv/bin/python benchmarks/calibrate_cpu.py [--passes 30] [--repeats 3]

Times ``--passes`` forward and backward passes of a small convolutional net on a
(4, 3, 64, 128) batch (the synthetic default's frame size) on one thread, and a
pure-Python loop (what Snakemake and the CLI's start-up spend), and prints the
median of ``--repeats`` of each in seconds as one JSON line. Run it beside a
`make test` timing (not during it) and compare only machines measured with it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--passes", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--process-cpu", action="store_true",
                    help="print only the CPU seconds (time.process_time) of one timed set of passes "
                         "(benchmarks/bench_concurrency.py runs several at once)")
    args = ap.parse_args()

    import torch

    torch.set_num_threads(1)
    torch.manual_seed(0)
    net = torch.nn.Sequential(
        torch.nn.Conv2d(3, 32, 3, padding=1), torch.nn.ReLU(), torch.nn.Conv2d(32, 64, 3, stride=2, padding=1),
        torch.nn.ReLU(), torch.nn.Conv2d(64, 64, 3, stride=2, padding=1), torch.nn.ReLU(),
        torch.nn.Conv2d(64, 1, 3, padding=1))
    x = torch.rand(4, 3, 64, 128)

    def torch_passes() -> float:
        t0 = time.perf_counter()
        for _ in range(args.passes):
            net.zero_grad()
            net(x).mean().backward()
        return time.perf_counter() - t0

    def python_loop() -> float:
        t0 = time.perf_counter()
        d: dict[int, int] = {}
        for i in range(2_000_000):
            d[i % 1000] = d.get(i % 1000, 0) + i
        return time.perf_counter() - t0

    torch_passes()  # warm-up
    if args.process_cpu:
        c0 = time.process_time()
        torch_passes()
        print(time.process_time() - c0)
        return
    print(json.dumps({"conv_passes_s": round(statistics.median(torch_passes() for _ in range(args.repeats)), 3),
                      "python_loop_s": round(statistics.median(python_loop() for _ in range(args.repeats)), 3),
                      "passes": args.passes}))


if __name__ == "__main__":
    main()
