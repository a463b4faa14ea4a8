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
