"""``orbsfm train``: one configured run, resumable, from the stores only.

Work state (latest and best checkpoints, the loss log) lives in ``{out}/train``
and survives a killed job; when the run completes, the finished files are
copied to ``{out}`` (the rule's protected outputs).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from orbsfm.cli.arguments import options_from
from orbsfm.data.snippets import SnippetDataset
from orbsfm.io.atomic import atomic_path, write_text
from orbsfm.io.readers import read_json
from orbsfm.provenance.sidecars import Recording
from orbsfm.train.options import RunOptions
from orbsfm.train.trainer import Trainer
from orbsfm.train.workstate import fingerprint, fresh_work_state


def _stores(names: list[str], prepared_dir: Path, orb_dir: Path, uses_orb: bool):
    prep = [prepared_dir / f"{n}.zarr" for n in names]
    orb = [orb_dir / f"{n}.zarr" for n in names] if uses_orb else None
    return prep, orb


def run(args: argparse.Namespace) -> int:
    import torch
    import yaml

    if args.threads:
        torch.set_num_threads(args.threads)
    opt = options_from(args.options, "--options", RunOptions.from_mapping)
    manifest = read_json(args.manifest, "training manifest", expect=dict, keys=("train", "val"))
    prep_dir, orb_dir, out = Path(args.prepared_dir), Path(args.orb_dir), Path(args.out)
    train_set = SnippetDataset(*_stores(manifest["train"], prep_dir, orb_dir, opt.uses_orb))
    val_set = SnippetDataset(*_stores(manifest["val"], prep_dir, orb_dir, opt.uses_orb)) if manifest["val"] else None
    work = out / "train"
    stores = [*train_set.prepared, *(train_set.orb or []), *(val_set.prepared if val_set else []),
              *((val_set.orb or []) if val_set else [])]
    fresh_work_state(work, fingerprint(opt.to_dict(), Path(args.manifest), [Path(p) for p in stores]))
    resolved = {"options": opt.to_dict(), "manifest": str(args.manifest), "prepared_dir": str(prep_dir),
                "orb_dir": str(orb_dir), "train_stores": manifest["train"], "val_stores": manifest["val"],
                "train_snippets": len(train_set), "val_snippets": 0 if val_set is None else len(val_set)}
    write_text(work / "config.yaml", yaml.safe_dump(resolved, sort_keys=False))
    trainer = Trainer(opt, train_set, val_set, work, device=args.device)
    trainer.resume()
    trainer.train(progress=not args.quiet)
    if val_set is not None:
        if trainer.iteration % opt.val_every:  # the final weights, unless the loop's last step validated them
            trainer.validate_and_keep_best()
    elif not (work / "checkpoint_best.pt").exists():
        trainer.save_checkpoint("best")  # no validation drives: the last weights are the best we know
    record = Recording("orbsfm train", [args.manifest, *stores])  # the outputs' sidecars: made from these
    for name in ("checkpoint_latest.pt", "checkpoint_best.pt", "log.csv", "config.yaml"):
        with atomic_path(out / name, record) as tmp:
            shutil.copyfile(work / name, tmp)
    kept = ("the last weights" if opt.best == "last" or val_set is None
            else f"the lowest validation loss, {trainer.best_val:.5f}")
    print(f"{out}: {trainer.iteration} iterations; checkpoint_best.pt holds {kept}")
    return 0
