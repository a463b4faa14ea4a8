"""The SSIM window: ``avg_pool2d(x, 3, 1)`` five times against one depthwise 3x3 convolution.

    make demo   # (or any run that leaves prepared/kitti_raw and its ORB cache)
    .venv/bin/python benchmarks/bench_ssim.py [--repeats 7] [--prepared DIR]

Two figures, one thread, in one process:
- the SSIM term alone, forward and backward, on a (4, 3, 64, 128) pair (the default's
  full scale, batch 4);
- a whole training step of each PoseNet under config/config.yaml's defaults, with the
  loss's SSIM computed the old way (five ``AvgPool2d(3, 1)`` calls, as monodepth2 and
  SC-SfMLearner write it) and the new way (:func:`orbsfm.models.losses.box_mean3` on
  the five maps stacked), interleaved step by step on the same batches.
Prints medians and the ratio new / old, and the largest difference of the two SSIM maps.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def old_ssim_forward(self, x, y):
    """The SSIM before: five AvgPool2d(3, 1) calls (bound to orbsfm's SSIM module)."""
    import torch
    import torch.nn.functional as F

    x, y = self.refl(x), self.refl(y)
    mu_x, mu_y = F.avg_pool2d(x, 3, 1), F.avg_pool2d(y, 3, 1)
    sigma_x = F.avg_pool2d(x * x, 3, 1) - mu_x**2
    sigma_y = F.avg_pool2d(y * y, 3, 1) - mu_y**2
    sigma_xy = F.avg_pool2d(x * y, 3, 1) - mu_x * mu_y
    n = (2 * mu_x * mu_y + self.C1) * (2 * sigma_xy + self.C2)
    d = (mu_x**2 + mu_y**2 + self.C1) * (sigma_x + sigma_y + self.C2)
    return torch.clamp((1 - n / d) / 2, 0, 1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--prepared", type=Path, default=REPO / "prepared" / "kitti_raw")
    ap.add_argument("--orb", type=Path, default=None, help="the ORB cache of --prepared (default: the config's)")
    args = ap.parse_args()

    import types

    import torch

    from orbsfm.data.snippets import SnippetDataset
    from orbsfm.models import losses
    from orbsfm.orb.params import OrbParams, orb_id
    from orbsfm.train.options import RunOptions
    from orbsfm.train.trainer import Trainer

    torch.set_num_threads(1)
    ssim = losses._SSIM
    new_forward, old_forward = ssim.forward, types.MethodType(old_ssim_forward, ssim)

    # the term alone
    g = torch.Generator().manual_seed(0)
    x = torch.rand(4, 3, 64, 128, generator=g, requires_grad=True)
    y = torch.rand(4, 3, 64, 128, generator=g)
    with torch.no_grad():
        diff = float((new_forward(x, y) - old_forward(x, y)).abs().max())
    times = {"old": [], "new": []}
    for _ in range(args.repeats):
        for name, fwd in (("old", old_forward), ("new", new_forward)):
            t0 = time.perf_counter()
            for _ in range(10):
                fwd(x, y).mean().backward()
            times[name].append((time.perf_counter() - t0) / 10)
    old, new = (statistics.median(times[k]) for k in ("old", "new"))
    print(f"SSIM term, forward + backward: old {old * 1e3:.2f} ms, new {new * 1e3:.2f} ms, "
          f"ratio {new / old:.3f}; largest difference of the maps {diff:.2e}")

    # whole steps
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    prepared = sorted(args.prepared.glob("*.zarr"))
    orb_dir = args.orb or REPO / "orb" / orb_id(OrbParams.from_mapping(config["orb"])) / "kitti_raw"
    orb = [orb_dir / p.name for p in prepared]
    if not prepared or not all(o.exists() for o in orb):
        raise SystemExit(f"no prepared stores with their ORB cache under {args.prepared}: run `make demo` first")
    for posenet in ("baseline", "concat", "attention"):
        opt = RunOptions.from_mapping({**config["training"]["defaults"], "posenet": posenet,
                                       "iterations": 10**6, "checkpoint_every": 10**9})
        with tempfile.TemporaryDirectory() as tmp:
            trainer = Trainer(opt, SnippetDataset(prepared, orb if opt.uses_orb else None), None, tmp, device="cpu")
            batches = list(trainer._loader(0, args.repeats + 1))
            trainer.step(batches[0])  # warm-up
            times = {"old": [], "new": []}
            for batch in batches[1:]:
                for name, fwd in (("old", old_forward), ("new", new_forward)):
                    ssim.forward = fwd
                    t0 = time.perf_counter()
                    trainer.step(batch)
                    times[name].append(time.perf_counter() - t0)
            ssim.forward = new_forward
        old, new = (statistics.median(times[k]) for k in ("old", "new"))
        print(f"{posenet} training step: old {old:.3f} s, new {new:.3f} s, ratio {new / old:.3f}")


if __name__ == "__main__":
    main()
