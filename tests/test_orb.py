"""ORB cache: exactly cv2's output, stored sparse; densified exactly as specified."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from orbsfm.io.images import read_rgb
from orbsfm.io.sequence import SequenceSource
from orbsfm.io.atomic import atomic_directory
from orbsfm.io.store import PreparedWriter, open_prepared
from orbsfm.orb.dense import densify, flip_dense
from orbsfm.orb.extract import extract_sequence, make_detector
from orbsfm.orb.params import OrbParams, orb_id
from orbsfm.orb.store import RECORD_BYTES, open_orb
from orbsfm.prepare.stage import prepare_sequence

SIZE = (832, 256)


def _store_from_frames(path: Path, frames: np.ndarray) -> Path:
    n, h, w, _ = frames.shape
    with atomic_directory(path) as tmp:
        wr = PreparedWriter(tmp, n, (w, h))
        for f in frames:
            wr.append(f)
        wr.finish(K=np.eye(3), frame_ids=np.arange(n), timestamps=np.arange(n) * 0.1, poses=None,
                  attrs={"dataset": "test", "sequence": path.stem, "size": [w, h], "frames_total": n})
    return path


def _assert_cache_is_cv2(orb_path: Path, frames: np.ndarray, params: OrbParams, gray_fn) -> int:
    cache = open_orb(orb_path)
    got = cache.frames(0, len(cache))
    det = make_detector(params)
    total = 0
    for i, rgb in enumerate(frames):
        kps, des = det.detectAndCompute(gray_fn(rgb), None)
        n = len(kps)
        total += n
        assert got.count[i] == n
        assert np.array_equal(got.xy[i, :n], np.array([k.pt for k in kps], np.float32).reshape(n, 2))
        assert np.array_equal(got.response[i, :n], np.array([k.response for k in kps], np.float32))
        assert np.array_equal(got.angle[i, :n], np.array([k.angle for k in kps], np.float32))
        assert np.array_equal(got.octave[i, :n], np.array([k.octave for k in kps]))
        assert np.array_equal(got.descriptors[i, :n], des if n else np.zeros((0, 32), np.uint8))
        # KeyPoint.size is patchSize * scaleFactor**octave: derivable, so not stored
        assert all(k.size == np.float32(params.patch_size * params.scale_factor ** k.octave) for k in kps)
        assert not got.descriptors[i, n:].any() and not got.xy[i, n:].any()
    return total


def test_orb_id_is_a_stable_hash_of_every_parameter():
    base = OrbParams()
    assert orb_id(base) == "c19566eee6"  # pinned: the same folder on every machine
    assert orb_id(OrbParams.from_mapping({"nfeatures": 1000, "scale_factor": 2})) == orb_id(base)
    ids = {orb_id(replace(base, **{k: v})) for k, v in [("nfeatures", 500), ("scale_factor", 1.2), ("nlevels", 4),
           ("edge_threshold", 19), ("first_level", 1), ("score_type", "fast"), ("patch_size", 19),
           ("fast_threshold", 10), ("gray", "bgr")]}
    assert len(ids) == 9 and orb_id(base) not in ids
    with pytest.raises(ValueError, match="unknown ORB parameter"):
        OrbParams.from_mapping({"n_features": 10})


@pytest.fixture(scope="module")
def prepared_synthetic(tiny_trees, tmp_path_factory) -> Path:
    from orbsfm.io.kitti_odometry import read_sequence

    out = tmp_path_factory.mktemp("orb") / "00.zarr"
    prepare_sequence(read_sequence(tiny_trees["kitti_odometry"], "00", 2), out, SIZE, progress=False)
    return out


@pytest.mark.parametrize("gray", ["rgb", "bgr"])
def test_cache_holds_exactly_what_cv2_returns_on_synthetic_frames(prepared_synthetic, tmp_path, gray):
    params = OrbParams(gray=gray)
    out = tmp_path / "orb.zarr"
    extract_sequence(prepared_synthetic, out, params, progress=False)
    frames = open_prepared(prepared_synthetic).rgb[:]
    if gray == "rgb":
        fn = lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY)
    else:  # the released code handed the RGB array to ORB as is
        fn = lambda im: im
    total = _assert_cache_is_cv2(out, frames, params, fn)
    assert total / len(frames) > 600  # the synthetic world is textured enough
    attrs = open_orb(out).attrs
    assert attrs["orb_id"] == orb_id(params) and attrs["prepared_store"] == str(prepared_synthetic)


def test_gray_modes_differ_on_colour_frames(prepared_synthetic, tmp_path):
    a, b = tmp_path / "rgb.zarr", tmp_path / "bgr.zarr"
    extract_sequence(prepared_synthetic, a, OrbParams(gray="rgb"), progress=False)
    extract_sequence(prepared_synthetic, b, OrbParams(gray="bgr"), progress=False)
    fa, fb = open_orb(a).frames(0, 1), open_orb(b).frames(0, 1)
    assert not np.array_equal(fa.xy, fb.xy)


def test_cache_is_exact_on_real_kitti_frames(reference, tmp_path):
    """Real colour (2011_09_28, camera 02) and gray (odometry 06) frames at 832x256."""
    color = sorted((reference / "real_frames" / "kitti_raw_2011_09_28_color" / "image_02" / "data").glob("*.png"))
    gray = sorted((reference / "real_frames" / "kitti_odometry_06_gray" / "image_0").glob("*.png"))[:6]
    for name, files in (("color", color), ("gray", gray)):
        src = SequenceSource(dataset="real", name=name, frames=files, frame_ids=[f.stem for f in files],
                             timestamps=np.arange(len(files)) * 0.1, K=np.eye(3), size=(0, 0))
        prep = tmp_path / f"{name}.zarr"
        prepare_sequence(src, prep, SIZE, progress=False)
        out = tmp_path / f"{name}_orb.zarr"
        extract_sequence(prep, out, OrbParams(), progress=False)
        frames = np.stack([cv2.resize(read_rgb(f), SIZE, interpolation=cv2.INTER_AREA) for f in files])
        total = _assert_cache_is_cv2(out, frames, OrbParams(), lambda im: cv2.cvtColor(im, cv2.COLOR_RGB2GRAY))
        # scale factor 2 at 256 px: only 3 levels have room (502 + 251 + 125 of the 1000 asked for)
        assert 500 < total / len(files) <= 878


def test_textureless_frame_gives_no_keypoints_and_an_empty_map(tmp_path):
    frames = np.full((3, 256, 832, 3), 127, np.uint8)
    prep = _store_from_frames(tmp_path / "flat.zarr", frames)
    out = tmp_path / "flat_orb.zarr"
    summary = extract_sequence(prep, out, OrbParams(), progress=False)
    assert summary["mean_keypoints"] == 0
    f = open_orb(out).frames(0, 3)
    assert f.count.tolist() == [0, 0, 0]
    dense = densify(torch.from_numpy(f.xy), torch.from_numpy(f.descriptors), torch.from_numpy(f.response),
                    torch.from_numpy(f.count), 256, 832)
    assert dense.shape == (3, 33, 256, 832) and not dense.any()


def test_frames_too_small_for_the_pyramid_are_refused_clearly(tmp_path):
    from orbsfm.errors import InputError

    prep = _store_from_frames(tmp_path / "tiny.zarr", np.zeros((3, 64, 96, 3), np.uint8))
    with pytest.raises(InputError, match="frames of 96x64 are too small for 8 ORB levels at scale factor 2.0"):
        extract_sequence(prep, tmp_path / "o.zarr", OrbParams(), progress=False)
    extract_sequence(prep, tmp_path / "o.zarr", OrbParams(nlevels=4), progress=False)


def _reference_densify(xy, desc, resp, count, h, w, flag, rounding, collisions):
    """Plain loop, keypoint by keypoint (what the sort-based version must equal)."""
    out = np.zeros((len(xy), 33, h, w), np.float32)
    for b in range(len(xy)):
        best: dict[tuple[int, int], tuple[float, int]] = {}
        for i in range(int(count[b])):
            x, y = xy[b, i]
            px = int(np.floor(x + 0.5)) if rounding == "round" else int(x)
            py = int(np.floor(y + 0.5)) if rounding == "round" else int(y)
            px, py = min(max(px, 0), w - 1), min(max(py, 0), h - 1)
            if collisions == "last" or (py, px) not in best or resp[b, i] >= best[(py, px)][0]:
                best[(py, px)] = (resp[b, i], i)
        for (py, px), (_, i) in best.items():
            out[b, 0, py, px] = flag
            out[b, 1:, py, px] = desc[b, i] / 255.0
    return out


@pytest.mark.parametrize("rounding", ["round", "trunc"])
@pytest.mark.parametrize("collisions", ["max_response", "last"])
def test_densify_equals_a_plain_loop_with_collisions(rounding, collisions):
    rng = np.random.default_rng(7)
    b, k, h, w = 3, 400, 9, 13  # 400 keypoints on 117 pixels: most collide
    xy = np.stack([rng.uniform(0, w - 1, (b, k)), rng.uniform(0, h - 1, (b, k))], -1).astype(np.float32)
    resp = rng.choice(np.linspace(0, 1, 50), (b, k)).astype(np.float32)  # repeated values: ties too
    desc = rng.integers(0, 256, (b, k, 32), dtype=np.uint8)
    count = np.array([400, 150, 0])
    flag = 1 / 255 if collisions == "last" else 1.0
    got = densify(torch.from_numpy(xy), torch.from_numpy(desc), torch.from_numpy(resp), torch.from_numpy(count),
                  h, w, flag_value=flag, rounding=rounding, collisions=collisions)
    want = _reference_densify(xy, desc, resp, count, h, w, flag, rounding, collisions)
    assert np.array_equal(got.numpy(), want)
    assert (got[0, 0] > 0).sum() >= 90 and not got[2].any()  # nearly every pixel hit; frame 2 empty


def test_collision_rules_pick_different_winners():
    xy = torch.tensor([[[5.2, 3.1], [4.9, 2.8]]])
    resp = torch.tensor([[0.9, 0.1]])
    desc = torch.tensor([[[10] * 32, [200] * 32]], dtype=torch.uint8)
    count = torch.tensor([2])
    strong = densify(xy, desc, resp, count, 8, 8)
    later = densify(xy, desc, resp, count, 8, 8, collisions="last", rounding="trunc", flag_value=1 / 255)
    assert strong[0, 1, 3, 5] == pytest.approx(10 / 255) and strong[0, 0, 3, 5] == 1.0
    # trunc puts the second keypoint on (2, 4), so nothing collides there
    assert later[0, 1, 3, 5] == pytest.approx(10 / 255) and later[0, 1, 2, 4] == pytest.approx(200 / 255)
    assert later[0, 0, 2, 4] == pytest.approx(1 / 255)
    last = densify(xy, desc, resp, count, 8, 8, collisions="last")
    assert last[0, 1, 3, 5] == pytest.approx(200 / 255)


def test_flipping_the_map_equals_flipping_keypoints_off_half_pixels():
    rng = np.random.default_rng(3)
    h, w, k = 16, 24, 60
    x = rng.integers(0, w, k) + rng.choice([0.1, 0.3, -0.2, 0.0], k)
    xy = torch.tensor(np.stack([np.clip(x, 0, w - 1), rng.integers(0, h, k)], -1)[None], dtype=torch.float32)
    resp = torch.rand(1, k)
    desc = torch.randint(0, 256, (1, k, 32), dtype=torch.uint8)
    count = torch.tensor([k])
    flipped_xy = xy.clone()
    flipped_xy[..., 0] = (w - 1) - flipped_xy[..., 0]
    assert torch.equal(flip_dense(densify(xy, desc, resp, count, h, w)), densify(flipped_xy, desc, resp, count, h, w))


def test_densify_checks_shapes():
    with pytest.raises(ValueError, match=r"xy must be \(B, K, 2\)"):
        densify(torch.zeros(2, 3), torch.zeros(2, 3, 32, dtype=torch.uint8), torch.zeros(2, 3), torch.zeros(2), 4, 4)
    with pytest.raises(ValueError, match=r"descriptors must be \(B, K, 32\)"):
        densify(torch.zeros(2, 3, 2), torch.zeros(2, 3, 31, dtype=torch.uint8), torch.zeros(2, 3), torch.zeros(2), 4, 4)


def test_store_size_per_frame_is_small(prepared_synthetic, tmp_path):
    out = tmp_path / "orb.zarr"
    extract_sequence(prepared_synthetic, out, OrbParams(), progress=False)
    files = [p for p in (out / "records").rglob("*") if p.is_file()]
    per_frame = sum(p.stat().st_size for p in files) / len(open_orb(out))
    kps = open_orb(out).count.mean()
    assert per_frame <= RECORD_BYTES * kps + 2000  # at most the packed bytes: padding compresses away
    assert per_frame < 50_000


def test_orb_cli_refuses_a_mismatched_id_and_an_incomplete_store(prepared_synthetic, tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", "orb", *map(str, a)],
                                    capture_output=True, text=True)
    res = run("--store", prepared_synthetic, "--out", tmp_path / "o.zarr", "--orb-id", "0000000000")
    assert res.returncode == 2 and "does not match the parameters given (they hash to c19566eee6)" in res.stderr
    assert not (tmp_path / "o.zarr").exists()
    res = run("--store", tmp_path / "missing.zarr", "--out", tmp_path / "o.zarr")
    assert res.returncode == 2 and f"{tmp_path / 'missing.zarr'}: prepared store does not exist" in res.stderr


@pytest.mark.parametrize("flag", [1.0, 1 / 255])
def test_uint8_maps_are_255_times_the_float_map(flag):
    rng = np.random.default_rng(5)
    xy = torch.tensor(rng.uniform(0, 30, (2, 80, 2)), dtype=torch.float32)
    desc = torch.randint(0, 256, (2, 80, 32), dtype=torch.uint8)
    resp, count = torch.rand(2, 80), torch.tensor([80, 33])
    f = densify(xy, desc, resp, count, 31, 31, flag_value=flag)
    u = densify(xy, desc, resp, count, 31, 31, flag_value=flag, dtype=torch.uint8)
    assert u.dtype == torch.uint8 and torch.equal(u.float() / 255, f)


def test_frames_read_from_the_chunk_files_equal_zarrs_and_compressed_stores_go_through_zarr(tmp_path):
    from orbsfm.io.store import PreparedWriter, open_prepared

    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (7, 16, 24, 3), dtype=np.uint8)
    for compression in ("none", "lz4"):
        out = tmp_path / f"{compression}.zarr"
        w = PreparedWriter(out, 7, (24, 16), block=3, compression=compression)
        for f in frames:
            w.append(f)
        w.finish(K=np.eye(3), frame_ids=np.arange(7), timestamps=np.arange(7.0), poses=None, attrs={})
        p = open_prepared(out)
        assert (p._chunk_files() is not None) == (compression == "none")
        for a, b in ((0, 7), (2, 5), (6, 9), (5, 5)):
            got = p.frames(a, b)
            assert got.dtype == np.uint8 and np.array_equal(got, p.rgb[a:b]) and np.array_equal(got, frames[a:b])


def test_packing_keeps_every_field_as_cv2_gives_it():
    import cv2

    from orbsfm.orb.store import RECORD, pack

    kps = [cv2.KeyPoint(1.5, 2.25, 31, 12.5, 0.001234567, 2), cv2.KeyPoint(100.0, 7.0, 31, 359.9, 3.5e-5, 0)]
    des = np.arange(64, dtype=np.uint8).reshape(2, 32)
    rec, n = pack(kps, des, 4)
    r = rec.view(RECORD).reshape(4)
    assert n == 2 and r["x"].tolist()[:2] == [1.5, 100.0] and r["y"].tolist()[:2] == [2.25, 7.0]
    assert r["response"][:2].tolist() == [np.float32(kp.response) for kp in kps]
    assert r["angle"][:2].tolist() == [np.float32(kp.angle) for kp in kps] and r["octave"].tolist() == [2, 0, 0, 0]
    assert (r["descriptor"][:2] == des).all() and not r["descriptor"][2:].any()


@pytest.mark.parametrize("n", [8, 13, 64, 70])
def test_orb_records_written_as_chunk_files_are_the_bytes_zarr_writes(tmp_path, n):
    from orbsfm.orb.store import RECORD_BYTES, OrbWriter

    rng = np.random.default_rng(n)
    frames = [(np.where(rng.random((50, RECORD_BYTES)) < 0.6, rng.integers(0, 256, (50, RECORD_BYTES)), 0)
               .astype(np.uint8), int(rng.integers(0, 50))) for _ in range(n)]
    stores = {}
    for direct in (True, False):
        w = OrbWriter(tmp_path / f"{direct}.zarr", n, 50, block=16, direct=direct)
        assert (w._chunk_file is not None) == direct
        for rec, count in frames:
            w.append(rec, count)
        w.finish({"x": 1})
        stores[direct] = tmp_path / f"{direct}.zarr"
    files = sorted(p.relative_to(stores[False]) for p in stores[False].rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(stores[True]) for p in stores[True].rglob("*") if p.is_file())
    for f in files:
        assert (stores[True] / f).read_bytes() == (stores[False] / f).read_bytes(), f


def test_an_orb_chunk_cut_to_any_length_is_an_input_error_naming_its_frames(tmp_path):
    """c-blosc 1 decodes from its header alone, so a cut chunk was read past its end (other
    records, or a segmentation fault: CI, stop 30). Every cut length, the header's own 16 bytes
    included, is now refused; chunk 1 still reads, and so does the whole chunk put back."""
    from conftest import first_chunk
    from orbsfm.errors import InputError
    from orbsfm.orb.store import RECORD_BYTES, OrbWriter, open_orb

    rng = np.random.default_rng(3)
    n, k = 16, 200
    w = OrbWriter(tmp_path / "s.zarr", n, k, block=16)
    for _ in range(n):
        w.append(np.where(rng.random((k, RECORD_BYTES)) < 0.5, rng.integers(0, 256, (k, RECORD_BYTES)), 0)
                 .astype(np.uint8), k)
    w.finish({})
    whole = open_orb(tmp_path / "s.zarr").frames(0, n).descriptors
    chunk = first_chunk(tmp_path / "s.zarr", "records")
    full = chunk.read_bytes()
    cuts = [0, 1, 15, 16, 17, len(full) // 4, len(full) // 2, len(full) - 1]
    for cut in cuts:
        chunk.write_bytes(full[:cut])
        store = open_orb(tmp_path / "s.zarr")
        with pytest.raises(InputError) as e:
            store.frames(0, 8)
        assert str(e.value).startswith(f"{tmp_path / 's.zarr'}: frames 0-7 cannot be read: a damaged chunk"), e.value
        assert f"a blosc chunk of {cut} bytes" in str(e.value), e.value
        assert np.array_equal(store.frames(8, n).descriptors, whole[8:])
    chunk.write_bytes(full)
    assert np.array_equal(open_orb(tmp_path / "s.zarr").frames(0, n).descriptors, whole)
