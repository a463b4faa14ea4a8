"""The training dataset reads snippets from the stores only."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import make_stores
from orbsfm.data.snippets import SnippetDataset
from orbsfm.io.store import open_prepared
from orbsfm.orb.dense import densify
from orbsfm.orb.store import open_orb


@pytest.fixture(scope="module")
def stores(tiny_trees, tmp_path_factory):
    return make_stores(tiny_trees, tmp_path_factory.mktemp("snippets"), (416, 128))


def test_snippets_cover_every_window_of_every_sequence(stores):
    ds = SnippetDataset(*stores, length=3)
    assert len(ds) == 2 * (4 - 3 + 1)
    assert ds.locate(0) == (0, 0) and ds.locate(1) == (0, 1) and ds.locate(2) == (1, 0)
    with pytest.raises(IndexError):
        ds[4]


def test_a_sample_is_rgb_orb_intrinsics_and_ground_truth_from_the_stores(stores):
    ds = SnippetDataset(*stores, length=3)
    s = ds[3]  # second snippet of the vKITTI2 sequence: frames 1..3
    prep, orb = open_prepared(stores[0][1]), open_orb(stores[1][1])
    assert s["rgb"].shape == (3, 3, 128, 416) and s["rgb"].dtype == torch.float32
    assert torch.equal((s["rgb"] * 255).round().byte(), torch.from_numpy(prep.rgb[1:4]).permute(0, 3, 1, 2))
    assert torch.allclose(s["K"].double(), torch.from_numpy(prep.K))
    assert torch.equal(s["poses"], torch.from_numpy(prep.poses[1:4]))
    f = orb.frames(1, 4)
    assert torch.equal(s["orb_xy"], torch.from_numpy(f.xy)) and s["orb_count"].tolist() == f.count.tolist()
    assert s["orb_descriptors"].shape == (3, 1000, 32) and s["frame_ids"].tolist() == [1, 2, 3]


def test_dense_option_matches_densifying_later(stores):
    sparse = SnippetDataset(*stores)[0]
    dense = SnippetDataset(*stores, dense=True)[0]
    want = densify(sparse["orb_xy"], sparse["orb_descriptors"], sparse["orb_response"], sparse["orb_count"], 128, 416)
    assert dense["orb"].dtype == torch.uint8 and dense["orb"].shape == (3, 33, 128, 416)
    assert torch.equal(dense["orb"].float() / 255, want)
    assert (want[:, 0] == 1).sum() > 0


def test_dataloader_workers_open_their_own_stores(stores):
    ds = SnippetDataset(*stores)
    assert ds._open == {}
    ds[0]
    assert len(ds._open) == 1  # opened on first use
    loader = torch.utils.data.DataLoader(ds, batch_size=2, num_workers=2, shuffle=False)
    batches = list(loader)
    assert [b["index"].tolist() for b in batches] == [[0, 1], [2, 3]]
    assert batches[0]["rgb"].shape == (2, 3, 3, 128, 416) and batches[1]["orb_xy"].shape == (2, 3, 1000, 2)


def test_mismatched_stores_are_refused(stores, tmp_path):
    import shutil

    import zarr

    from orbsfm.errors import InputError

    with pytest.raises(ValueError, match="2 prepared stores but 1 ORB stores"):
        SnippetDataset(stores[0], stores[1][:1])
    short = tmp_path / "short.zarr"
    shutil.copytree(stores[0][0], short)
    zarr.open_group(str(short), mode="r+")["rgb"].resize((3, 128, 416, 3))  # one frame fewer than its ORB store
    with pytest.raises(InputError, match=f"{stores[1][0]}: has 4 frames, its prepared store {short} has 3"):
        SnippetDataset([short], [stores[1][0]])
