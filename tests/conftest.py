"""Shared fixtures: a tiny synthetic world in all three native layouts."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TINY_FRAMES = 4


def reference_dir() -> Path | None:
    """``ORBSFM_REFERENCE_DIR`` (real KITTI files), or None when unset or missing."""
    value = os.environ.get("ORBSFM_REFERENCE_DIR")
    if value and Path(value).is_dir():
        return Path(value)
    return None


@pytest.fixture(scope="module")
def one_torch_thread():
    """Small tensors on 2 shared cores: OpenMP threads spin against each other (30x slower measured)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def reference() -> Path:
    ref = reference_dir()
    if ref is None:
        pytest.skip("real KITTI reference files not available: set ORBSFM_REFERENCE_DIR to shared/reference")
    return ref


@pytest.fixture(scope="session")
def tiny_trees(tmp_path_factory) -> dict[str, Path]:
    """Render 4 frames of each layout at KITTI's native size (about 10 s)."""
    from orbsfm.synth import layouts

    root = tmp_path_factory.mktemp("synthetic")
    raw = root / "kitti_raw"
    layouts.write_kitti_raw_calib(raw / "2011_09_26")
    layouts.write_kitti_raw_drive(raw / "2011_09_26" / "2011_09_26_drive_0001_sync",
                                  layouts.make_drive(11, TINY_FRAMES))
    layouts.write_kitti_odometry(root / "kitti_odometry", "00", layouts.make_drive(12, TINY_FRAMES))
    layouts.write_vkitti2_scene(root / "vkitti2" / "Scene01", layouts.make_drive(13, TINY_FRAMES, stops=False),
                                ["clone", "fog"])
    return {"root": root, "kitti_raw": raw, "kitti_odometry": root / "kitti_odometry", "vkitti2": root / "vkitti2"}


def make_stores(trees: dict[str, Path], root: Path, size: tuple[int, int], orb_params=None):
    """Prepared + ORB stores of the tiny odometry 00 and vKITTI2 Scene01/clone sequences."""
    from orbsfm.io import kitti_odometry, vkitti2
    from orbsfm.orb.extract import extract_sequence
    from orbsfm.orb.params import OrbParams
    from orbsfm.prepare.stage import prepare_sequence

    prep, orb = [], []
    for name, src in (("00", kitti_odometry.read_sequence(trees["kitti_odometry"], "00", 2)),
                      ("Scene01_clone", vkitti2.read_scene(trees["vkitti2"], "01", "clone"))):
        p, o = root / f"{name}.zarr", root / f"{name}_orb.zarr"
        prepare_sequence(src, p, size, progress=False)
        extract_sequence(p, o, orb_params or OrbParams(), progress=False)
        prep.append(p)
        orb.append(o)
    return prep, orb


@pytest.fixture(scope="session")
def learning_stores(tmp_path_factory):
    """The learning tests' stores (the default's training drives and three unseen routes), rendered
    once for the whole session: the pytest-xdist workers share them through a file lock, so the
    learning files run on both workers and only the first renders (about 2 minutes)."""
    import json

    import yaml
    from filelock import FileLock

    from orbsfm.experiments.learning import TEST_ROUTE_SEEDS, Stores, build_stores

    shared = tmp_path_factory.getbasetemp().parent  # common to every worker of this session
    root, done = shared / "learning_stores", shared / "learning_stores.json"
    with FileLock(str(shared / "learning_stores.lock")):
        if not done.exists():
            config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
            stores = build_stores(root, config, TEST_ROUTE_SEEDS, base_dir=REPO)  # never tuned on
            done.write_text(json.dumps({"train": [str(p) for p in stores.train],
                                        "train_orb": [str(p) for p in stores.train_orb],
                                        "routes": [[n, str(p), str(o)] for n, p, o in stores.routes]}))
    d = json.loads(done.read_text())
    return Stores([Path(p) for p in d["train"]], [Path(p) for p in d["train_orb"]],
                  [(n, Path(p), Path(o)) for n, p, o in d["routes"]])


def pytest_collection_modifyitems(session, config, items):
    """The longest files first, so that pytest-xdist's loadfile (with --no-loadscope-reorder, as
    `make test` runs it, on 3 workers) hands them out at the start: attention's learning run (which
    renders the learning stores), the SLURM file (which mostly waits on the cluster's scheduling,
    so it costs little beside a training) and the end-to-end workflow, one a worker; then the
    concat and baseline learning runs (the stores ready by then) and SOA; then the rest in order."""
    first = ("test_learning_attention.py", "test_slurm.py", "test_workflow.py", "test_learning_concat.py",
             "test_learning_baseline.py", "test_adapt.py")
    rank = {name: i for i, name in enumerate(first)}
    items.sort(key=lambda item: rank.get(Path(str(item.fspath)).name, len(first)))
