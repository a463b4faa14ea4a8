"""The training loop of ORB-SfMLearner, read like the paper's section III.

One Trainer owns the networks, the optimizer and the loop; its short methods
are the steps of an iteration: ``process_batch`` (flip, normalise, densify ORB
on the device), ``predict_depths``, ``predict_poses``, ``compute_losses``,
then ``log`` and ``save_checkpoint``.

Reproducibility: the batch of iteration i and its flips are pure functions of
(seed, i) (see :mod:`orbsfm.train.sampler`), and the latest checkpoint holds
the networks, the optimizer and the iteration, so resuming after a kill
continues to the same weights as an uninterrupted run (exact on the CPU).
"""

from __future__ import annotations

import csv
import io
import logging
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch

from orbsfm.data.snippets import SnippetDataset, normalize_rgb
from orbsfm.errors import InputError, OrbsfmError, OutputError
from orbsfm.io.atomic import disk_full, write_text
from orbsfm.io.readers import parse_csv, read_text
from orbsfm.orb.dense import densify_batch
from orbsfm.models.build import pick_device
from orbsfm.train.checkpoint import load_checkpoint, save_checkpoint
from orbsfm.train.options import RunOptions
from orbsfm.train.sampler import IterationBatchSampler

log = logging.getLogger(__name__)

LOSS_TERMS = ("total", "photometric", "smoothness", "geometry")
JITTER_STREAM = 2**40  # added to the flips' seed: the jitter's draws are a stream of their own
STILL_STREAM = 2**41  # and the still pairs' noise another


def predict_depths(depth_net: torch.nn.Module, net_rgb: torch.Tensor, scales: int = 1, batches: str = "snippet",
                   target: int = 0) -> list[torch.Tensor]:
    """Depths of every frame of a batch of snippets at the ``scales`` finest decoder scales.

    Args:
        net_rgb: (B, L, 3, H, W) normalised frames.
        batches: "snippet" runs the DepthNet once on all B * L frames; "frame" once
            per frame position, ``target`` first, then the others in order (the
            released ``compute_depth``: in train mode BatchNorm sees each position's
            statistics apart).

    Returns:
        scale s: (B, L, 1, H / 2^s, W / 2^s) = 1 / disparity, full scale first.
    """
    b, l = net_rgb.shape[:2]
    if batches == "snippet":
        disps = depth_net(net_rgb.flatten(0, 1), all_scales=scales > 1)
        disps = disps[:scales] if isinstance(disps, list) else [disps]
        return [(1.0 / d).view(b, l, 1, *d.shape[-2:]) for d in disps]
    per_frame: dict[int, list[torch.Tensor]] = {}
    for f in [target, *(i for i in range(l) if i != target)]:
        d = depth_net(net_rgb[:, f], all_scales=scales > 1)
        per_frame[f] = d[:scales] if isinstance(d, list) else [d]
    return [torch.stack([1.0 / per_frame[f][s] for f in range(l)], 1) for s in range(len(per_frame[target]))]


class TrainingDiverged(OrbsfmError):
    """A loss became NaN or infinite."""


class Trainer:
    """Train DepthNet and a PoseNet on snippets from the stores.

    Args:
        options: the run's options.
        train_set, val_set: snippet datasets (val may be None).
        out_dir: ``models/{run}``: checkpoint_latest.pt, checkpoint_best.pt, log.csv.
        device: "cuda", "cpu" or None (CUDA when present).
    """

    def __init__(self, options: RunOptions, train_set: SnippetDataset, val_set: SnippetDataset | None,
                 out_dir: str | Path, device: str | None = None) -> None:
        from orbsfm.models.build import build_networks

        self.opt = options
        self.train_set, self.val_set = train_set, val_set
        self.out = Path(out_dir)
        self.device = pick_device(device)
        torch.manual_seed(options.seed)
        depth_net, pose_net = build_networks(options, pretrained_path=options.pretrained)
        self.depth_net, self.pose_net = depth_net.to(self.device), pose_net.to(self.device)
        self.parameters = list(self.depth_net.parameters()) + list(self.pose_net.parameters())
        self.optimizer = torch.optim.Adam(self.parameters, lr=options.lr)
        self.scaler = torch.amp.GradScaler("cuda", enabled=options.amp and self.device.type == "cuda")
        self.iteration = 0
        self.best_val = math.inf

    # ------------------------------------------------------------------ steps
    def process_batch(self, batch: dict[str, Any], iteration: int | None) -> dict[str, torch.Tensor]:
        """Move a batch to the device; flip and colour-jitter (training) and normalise; densify ORB.

        Returns ``rgb`` (B, 3, 3, H, W) in [0, 1] for the losses, ``net_rgb`` the
        normalised (and, with ``jitter``, jittered) copy the networks see, ``orb`` (B, 3, 33, H, W) or None, ``K``.
        """
        rgb = batch["rgb"].to(self.device, non_blocking=True)
        b, _, _, h, w = rgb.shape
        K = batch["K"].to(self.device).clone()
        orb = None
        if self.opt.uses_orb:
            orb = densify_batch(batch, self.device, h, w, **asdict(self.opt.densify))
        if iteration is not None and self.opt.flip:
            g = torch.Generator().manual_seed(self.opt.seed * 7919 + iteration)
            flip = (torch.rand(b, generator=g) < 0.5).to(self.device)
            flipped = flip.nonzero().flatten().tolist()
            if flipped:  # only the flipped snippets are rewritten, one by one (a third of torch.where's time)
                rgb = rgb.clone()
                for i in flipped:
                    rgb[i] = rgb[i].flip(-1)
                    if orb is not None:  # flip the finished map, as the released code does
                        orb[i] = orb[i].flip(-1)
            K[flip, 0, 2] = (w if self.opt.flip_cx == "w-cx" else w - 1) - K[flip, 0, 2]
        seen = rgb
        if iteration is not None and self.opt.jitter.p > 0:  # the networks see the jittered frames, the losses the stored
            from orbsfm.train.augment import jitter_snippets

            g = torch.Generator().manual_seed(self.opt.seed * 7919 + iteration + JITTER_STREAM)
            seen = jitter_snippets(rgb, self.opt.jitter, g)
        return {"rgb": rgb, "net_rgb": normalize_rgb(seen), "orb": orb, "K": K}

    def predict_depths(self, net_rgb: torch.Tensor) -> list[torch.Tensor]:
        """(B, L, 3, H, W) -> depths at the ``loss_scales`` finest decoder scales,
        scale s (B, L, 1, H/2^s, W/2^s) = 1 / disparity, full scale first."""
        return predict_depths(self.depth_net, net_rgb, self.opt.loss_scales, self.opt.depth_batches, target=1)

    def predict_poses(self, net_rgb: torch.Tensor, orb: torch.Tensor | None) -> dict[str, torch.Tensor]:
        """Forward (target -> reference) and inverse (reference -> target) poses, (B, 6) each,
        for references 0 and 2 around the target 1: keys ``tgt_to_ref0``, ``ref0_to_tgt``, ..."""
        out = {}
        both = getattr(self.pose_net, "antisymmetric", False)
        for ref in (0, 2):
            rgb_pair = torch.cat([net_rgb[:, 1], net_rgb[:, ref]], 1)
            orb_pair = None if orb is None else torch.cat([orb[:, 1], orb[:, ref]], 1)
            if both:  # one pass over both orders
                out[f"tgt_to_ref{ref}"], out[f"ref{ref}_to_tgt"] = self.pose_net.forward_and_reverse(rgb_pair, orb_pair)
                continue
            out[f"tgt_to_ref{ref}"] = self.pose_net(rgb_pair, orb_pair)
            rgb_pair = torch.cat([net_rgb[:, ref], net_rgb[:, 1]], 1)
            orb_pair = None if orb is None else torch.cat([orb[:, ref], orb[:, 1]], 1)
            out[f"ref{ref}_to_tgt"] = self.pose_net(rgb_pair, orb_pair)
        return out

    def compute_losses(self, inputs: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """The snippet loss over the ``loss_scales`` scales.

        With ``loss.scale_mode`` "images", scale s compares the snippet
        area-downsampled by 2^s, with the intrinsics scaled to match, under the
        decoder's disparity at that scale, and the scales are averaged
        (SfMLearner's multi-scale loss): a coarse scale sees a large image motion
        as a small one, inside the reach of the bilinear warp's gradient. With
        "upsampled_depth" (released) every scale's depth is upsampled to full size,
        the photometric and geometry terms are summed over scales and the
        smoothness is taken at scale 0 only. ``loss.images`` picks the frames the
        loss compares: [0, 1] or the networks' normalised ones (released). With
        ``still`` on, ``pose_scale`` is the real pairs' mean |pose| (no gradient).
        """
        from orbsfm.models.losses import snippet_loss

        depths = self.predict_depths(inputs["net_rgb"])
        poses = self.predict_poses(inputs["net_rgb"], inputs["orb"])
        pose_scale = None  # the real pairs' mean |pose|, for the still pairs' term only
        if self.opt.still.weight > 0:
            pose_scale = torch.stack([p.abs().mean() for p in poses.values()]).mean().detach()
        w, lo = self.opt.weights, self.opt.loss
        rgb = inputs["net_rgb"] if lo.images == "normalised" else inputs["rgb"]
        K, options = inputs["K"], lo.pair_options(self.iteration)
        total: dict[str, torch.Tensor] = {}
        if lo.scale_mode == "upsampled_depth":
            b, l, _, h, wd = rgb.shape
            for s, depth in enumerate(depths):
                if s:
                    depth = torch.nn.functional.interpolate(depth.flatten(0, 1), (h, wd), mode="nearest")
                    depth = depth.view(b, l, 1, h, wd)
                losses = snippet_loss(rgb, depth, poses, K, weights=(w.photometric, w.smoothness, w.geometry),
                                      **options)
                for k in ("photometric", "geometry") + (("smoothness",) if s == 0 else ()):
                    total[k] = total[k] + losses[k] if k in total else losses[k]
            total["total"] = w.photometric * total["photometric"] + w.smoothness * total["smoothness"] \
                + w.geometry * total["geometry"]
            return self._with_priors(total, poses, pose_scale)
        for s, depth in enumerate(depths):
            if s:
                b, l = rgb.shape[:2]
                rgb = torch.nn.functional.avg_pool2d(rgb.flatten(0, 1), 2).view(b, l, 3, *depth.shape[-2:])
                K = K.clone()
                K[:, :2, :2] /= 2
                K[:, :2, 2] = (K[:, :2, 2] + 0.5) / 2 - 0.5
            losses = snippet_loss(rgb, depth, poses, K, weights=(w.photometric, w.smoothness / 2**s, w.geometry),
                                  **options)
            for k, v in losses.items():
                total[k] = total.get(k, 0) + v / len(depths)
        return self._with_priors(total, poses, pose_scale)

    def _with_priors(self, total: dict[str, torch.Tensor], poses: dict[str, torch.Tensor],
                     pose_scale: torch.Tensor | None) -> dict[str, torch.Tensor]:
        """``total`` with the arc prior added (``weights.arc`` > 0, from iteration ``arc_from``:
        over every pose of the snippet, both orders) and ``pose_scale`` kept for the still pairs' term."""
        if self.opt.weights.arc > 0 and self.iteration >= self.opt.arc_from:
            from orbsfm.models.losses import arc_prior

            total["arc"] = arc_prior(torch.cat(list(poses.values())))
            total["total"] = total["total"] + self.opt.weights.arc * total["arc"]
        if pose_scale is not None:
            total["pose_scale"] = pose_scale
        return total

    def still_loss(self, inputs: dict[str, torch.Tensor], pose_scale: torch.Tensor) -> torch.Tensor:
        """Mean |pose| of the target frames' still pairs over ``pose_scale``, the real pairs' mean
        |pose| (:class:`~orbsfm.train.options.StillOptions`): a scalar."""
        from orbsfm.train.augment import still_pairs

        g = torch.Generator().manual_seed(self.opt.seed * 7919 + self.iteration + STILL_STREAM)
        a, b = still_pairs(inputs["rgb"][:, 1], self.opt.still, g)
        orb = inputs["orb"]
        orb_pair = None if orb is None else torch.cat([orb[:, 1], orb[:, 1]], 1)
        pose = self.pose_net(torch.cat([normalize_rgb(a), normalize_rgb(b)], 1), orb_pair)
        return pose.abs().mean() / (pose_scale + 1e-7)

    # ------------------------------------------------------------------- loop
    def _loader(self, start: int, stop: int):
        sampler = IterationBatchSampler(len(self.train_set), self.opt.batch_size, self.opt.seed, start, stop)
        return torch.utils.data.DataLoader(self.train_set, batch_sampler=sampler, num_workers=self.opt.num_workers,
                                           pin_memory=self.device.type == "cuda",
                                           persistent_workers=False)

    def train(self, stop_at: int | None = None, progress: bool = True) -> None:
        """Train from ``self.iteration`` to ``options.iterations`` (or ``stop_at``)."""
        from tqdm import tqdm

        stop = min(self.opt.iterations, stop_at or self.opt.iterations)
        if self.iteration >= stop:
            return
        self.depth_net.train()
        self.pose_net.train()
        bar = tqdm(total=stop - self.iteration, desc=f"train {self.out.name}", unit="it", disable=not progress,
                   mininterval=1.0)
        t_wait = t_start = time.perf_counter()
        waited = 0.0
        for batch in self._loader(self.iteration, stop):
            waited += time.perf_counter() - t_wait
            losses = self.step(batch)
            self.iteration += 1
            self.log(losses, waited, time.perf_counter() - t_start)
            bar.set_postfix({k: f"{v:.4f}" for k, v in losses.items()}, refresh=False)
            bar.update(1)
            if self.val_set is not None and self.iteration % self.opt.val_every == 0:
                self.validate_and_keep_best()
            if self.iteration % self.opt.checkpoint_every == 0 or self.iteration == stop:
                self.save_checkpoint("latest")
            t_wait = time.perf_counter()
        bar.close()

    def step(self, batch: dict[str, Any]) -> dict[str, float]:
        inputs = self.process_batch(batch, self.iteration)
        self.pose_net.swap_weight = self.opt.swap_weight_at(self.iteration)
        with torch.autocast(self.device.type, enabled=self.scaler.is_enabled()):
            losses = self.compute_losses(inputs)
            if self.opt.still.weight > 0 and self.pose_net.swap_weight > 0:
                weight = self.opt.still.weight * self.pose_net.swap_weight
                losses["total"] = losses["total"] + weight * self.still_loss(inputs, losses["pose_scale"])
        values = {k: float(losses[k].detach()) for k in LOSS_TERMS}
        if not all(math.isfinite(v) for v in values.values()):
            latest = self.out / "checkpoint_latest.pt"
            kept = (f"the last good checkpoint {latest} is kept, unchanged" if latest.exists()
                    else "no checkpoint had been written yet")
            raise TrainingDiverged(
                f"{self.out}: loss became non-finite at iteration {self.iteration + 1} "
                f"({', '.join(f'{k}={v}' for k, v in values.items())}); {kept}")
        for group in self.optimizer.param_groups:
            group["lr"] = self.opt.lr_at(self.iteration)
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(losses["total"]).backward()
        self.scaler.step(self.optimizer)
        self.scaler.update()
        return values

    @torch.no_grad()
    def validate(self) -> float:
        """Mean total loss over the first ``val_snippets`` validation snippets (no flip)."""
        assert self.val_set is not None
        self.pose_net.swap_weight = 1.0  # the network as inference will see it
        self.depth_net.eval()
        self.pose_net.eval()
        n = min(len(self.val_set), self.opt.val_snippets)
        total, count = 0.0, 0
        for start in range(0, n, self.opt.batch_size):
            items = [self.val_set[i] for i in range(start, min(n, start + self.opt.batch_size))]
            batch = torch.utils.data.default_collate(items)
            losses = self.compute_losses(self.process_batch(batch, None))
            total += float(losses["total"]) * len(items)
            count += len(items)
        self.depth_net.train()
        self.pose_net.train()
        return total / max(count, 1)

    def validate_and_keep_best(self) -> None:
        val = self.validate()
        self._append_csv({"iteration": self.iteration, "val_total": val})
        if val < self.best_val or self.opt.best == "last":
            self.best_val = val
            self.save_checkpoint("best")

    # ------------------------------------------------------------ bookkeeping
    def log(self, losses: dict[str, float], waited_s: float, elapsed_s: float) -> None:
        self._append_csv({"iteration": self.iteration, **losses, "lr": self.optimizer.param_groups[0]["lr"],
                          "data_wait_s": round(waited_s, 4), "elapsed_s": round(elapsed_s, 4)})

    CSV_FIELDS = ("iteration", *LOSS_TERMS, "val_total", "lr", "data_wait_s", "elapsed_s")

    @classmethod
    def _csv_text(cls, rows: list[dict[str, Any]], header: bool) -> str:
        """``rows`` as the training log's CSV lines (the header first, with ``header``)."""
        text = io.StringIO()
        writer = csv.DictWriter(text, fieldnames=cls.CSV_FIELDS)
        if header:
            writer.writeheader()
        writer.writerows(rows)
        return text.getvalue()

    def _append_csv(self, row: dict[str, Any]) -> None:
        """Append one row, whole or not at all: a write the disk cannot take is cut back to
        the rows before it and named (:class:`OutputError`)."""
        path = self.out / "log.csv"
        new = not path.exists()
        self.out.mkdir(parents=True, exist_ok=True)
        text = self._csv_text([row], header=new)
        size = 0 if new else path.stat().st_size
        try:
            with path.open("a", newline="") as f:
                f.write(text)
        except OSError as e:
            if new:
                path.unlink(missing_ok=True)
            else:
                with open(path, "r+b") as f:  # cutting a file back needs no space
                    f.truncate(size)
            if disk_full(e):
                raise OutputError(path, f"no space left on the device to log iteration {row['iteration']}; "
                                        "the log is kept up to the row before") from None
            raise

    def state(self) -> dict[str, Any]:
        return {"depth_net": self.depth_net.state_dict(), "pose_net": self.pose_net.state_dict(),
                "optimizer": self.optimizer.state_dict(), "scaler": self.scaler.state_dict(),
                "iteration": self.iteration, "best_val": self.best_val, "options": self.opt.to_dict()}

    def save_checkpoint(self, kind: str) -> Path:
        path = self.out / f"checkpoint_{kind}.pt"
        save_checkpoint(path, self.state())
        return path

    def resume(self, path: str | Path | None = None) -> bool:
        """Load the latest checkpoint if there is one; drop log rows written after it."""
        path = Path(path) if path else self.out / "checkpoint_latest.pt"
        if not path.is_file():
            return False
        state = load_checkpoint(path)
        self.depth_net.load_state_dict(state["depth_net"])
        self.pose_net.load_state_dict(state["pose_net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.scaler.load_state_dict(state["scaler"])
        self.iteration = int(state["iteration"])
        self.best_val = float(state["best_val"])
        self._truncate_log(self.iteration)
        log.info("resumed %s at iteration %d", path, self.iteration)
        return True

    def _truncate_log(self, iteration: int) -> None:
        """Keep the log's rows up to ``iteration`` (a resumed run writes the later ones again),
        dropping a last row a kill cut short (no line end); rewritten atomically."""
        path = self.out / "log.csv"
        if not path.exists():
            return
        text = read_text(path, "training log")
        rows = parse_csv(text[: text.rfind("\n") + 1], path, "training log", columns=self.CSV_FIELDS)
        try:
            rows = [r for r in rows if int(r["iteration"]) <= iteration]
        except ValueError as e:
            raise InputError(path, f"training log has an iteration that is not a whole number ({e})") from None
        write_text(path, self._csv_text(rows, header=True))
