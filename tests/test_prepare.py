"""Preparation: native trees -> stores with resized frames, scaled K, poses."""

from __future__ import annotations

import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from conftest import TINY_FRAMES
from orbsfm.core.geometry import scale_intrinsics
from orbsfm.io import kitti_odometry, kitti_raw, vkitti2
from orbsfm.io.images import read_rgb
from orbsfm.io.store import open_prepared

SIZE = (416, 128)


def orbsfm(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", *map(str, args)],
                          capture_output=True, text=True)


def _check_store(store, src, keep=None):
    p = open_prepared(store)
    keep = list(range(len(src.frames))) if keep is None else keep
    assert len(p) == len(keep) and p.size == SIZE
    assert p.rgb.dtype == np.uint8 and p.rgb.shape == (len(keep), SIZE[1], SIZE[0], 3)
    expected = cv2.resize(read_rgb(src.frames[keep[-1]]), SIZE, interpolation=cv2.INTER_AREA)
    assert np.array_equal(p.rgb[len(keep) - 1], expected)
    assert np.allclose(p.K, scale_intrinsics(src.K, (1242, 375), SIZE))
    assert p.frame_ids.tolist() == [int(src.frame_ids[i]) for i in keep]
    assert np.allclose(p.timestamps, src.timestamps[keep])
    assert np.allclose(p.poses, src.poses[keep])
    assert p.attrs["original_size"] == [1242, 375]
    prov = p.attrs["provenance"]
    assert prov["stage"] == "prepare" and prov["sources"]["images"] == src.sources["images"]
    return p


def test_prepare_kitti_raw_drive(tiny_trees, tmp_path):
    out = tmp_path / "2011_09_26_drive_0001_03.zarr"
    res = orbsfm("prepare", "kitti-raw", "--root", tiny_trees["kitti_raw"], "--drive", "2011_09_26_drive_0001",
                 "--camera", "03", "--min-speed", "0", "--size", "416x128", "--out", out)
    assert res.returncode == 0, res.stderr
    src = kitti_raw.read_drive(tiny_trees["kitti_raw"], "2011_09_26_drive_0001", "03")
    p = _check_store(out, src)
    assert p.attrs["sequence"] == "2011_09_26_drive_0001_03"
    assert p.attrs["provenance"]["parameters"]["selection"] == {"rule": "oxts_speed", "min_speed_mps": 0.0}
    assert not list(tmp_path.glob(".*tmp*"))


def test_prepare_kitti_odometry_and_vkitti2(tiny_trees, tmp_path):
    out = tmp_path / "00.zarr"
    assert orbsfm("prepare", "kitti-odometry", "--root", tiny_trees["kitti_odometry"], "--sequence", "00",
                  "--size", "416x128", "--out", out).returncode == 0
    _check_store(out, kitti_odometry.read_sequence(tiny_trees["kitti_odometry"], "00", 2))
    out = tmp_path / "Scene01_fog.zarr"
    res = orbsfm("prepare", "vkitti2", "--root", tiny_trees["vkitti2"], "--scene", "01", "--condition", "fog",
                 "--size", "416x128", "--out", out)
    assert res.returncode == 0, res.stderr
    _check_store(out, vkitti2.read_scene(tiny_trees["vkitti2"], "01", "fog"))


def test_static_frames_are_removed_by_oxts_speed(tiny_trees, tmp_path):
    """Frames 1 and 2 made static (speed 0 in their OXTS packets) are dropped."""
    root = tmp_path / "kitti_raw"
    shutil.copytree(tiny_trees["kitti_raw"], root)
    oxts = root / "2011_09_26" / "2011_09_26_drive_0001_sync" / "oxts" / "data"
    for i in (1, 2):
        f = oxts / f"{i:010d}.txt"
        vals = f.read_text().split()
        vals[6:11] = ["0.0"] * 5  # vn ve vf vl vu
        f.write_text(" ".join(vals) + "\n")
    src = kitti_raw.read_drive(root, "2011_09_26_drive_0001", "02")
    assert src.speed[1] == 0 and src.speed[2] == 0 and src.speed[3] > 1
    out = tmp_path / "s.zarr"
    assert orbsfm("prepare", "kitti-raw", "--root", root, "--drive", "2011_09_26_drive_0001", "--camera", "02",
                  "--min-speed", "1.0", "--size", "416x128", "--out", out).returncode == 0
    # frame 1 still covers half of the 0->1 interval at full speed; 2 is fully static
    p = _check_store(out, src, keep=[0, 1, 3])
    assert p.attrs["frames_total"] == TINY_FRAMES and p.attrs["frames_kept"] == 3


def test_static_frame_list(tiny_trees, tmp_path):
    lst = tmp_path / "static.txt"
    lst.write_text("2011_09_26 2011_09_26_drive_0001_sync 0000000002\n2011_09_26 2011_09_26_drive_0009_sync 0000000001\n")
    out = tmp_path / "s.zarr"
    res = orbsfm("prepare", "kitti-raw", "--root", tiny_trees["kitti_raw"], "--drive", "2011_09_26_drive_0001",
                 "--camera", "02", "--static-frames", lst, "--size", "416x128", "--out", out)
    assert res.returncode == 0, res.stderr
    assert open_prepared(out).frame_ids.tolist() == [0, 1, 3]


def test_reference_static_frame_list_parses(reference):
    static = kitti_raw.read_static_frames(reference / "splits" / "static_frames.txt")
    assert sum(len(v) for v in static.values()) == 8044
    assert "0000000386" in static["2011_09_26_drive_0009"]


def test_info_prints_the_store(tiny_trees, tmp_path):
    import json

    out = tmp_path / "00.zarr"
    orbsfm("prepare", "kitti-odometry", "--root", tiny_trees["kitti_odometry"], "--sequence", "00",
           "--size", "416x128", "--out", out)
    res = orbsfm("info", out)
    info = json.loads(res.stdout)
    assert info["frames"] == TINY_FRAMES and info["size"] == [416, 128] and info["has_poses"] is True


@pytest.mark.parametrize("codec", ["lz4", "zstd"])
def test_compressed_stores_hold_the_same_frames(tiny_trees, tmp_path, codec):
    plain, packed = tmp_path / "plain.zarr", tmp_path / f"{codec}.zarr"
    for out, c in ((plain, "none"), (packed, codec)):
        assert orbsfm("prepare", "kitti-odometry", "--root", tiny_trees["kitti_odometry"], "--sequence", "00",
                      "--size", "416x128", "--compression", c, "--out", out).returncode == 0
    a, b = open_prepared(plain), open_prepared(packed)
    assert np.array_equal(a.rgb[:], b.rgb[:])
    assert b.attrs["provenance"]["parameters"]["compression"] == codec
    size = lambda p: sum(f.stat().st_size for f in (p / "rgb").rglob("*") if f.is_file())
    assert size(packed) < 0.9 * size(plain)
    # a compressed frame cut short is named by its reader (lz4: c-blosc decodes from its header alone,
    # orbsfm/io/checked_blosc.py checks the length first), and the other frames still read
    from conftest import first_chunk
    from orbsfm.errors import InputError

    chunk = first_chunk(packed, "rgb")
    chunk.write_bytes(chunk.read_bytes()[: chunk.stat().st_size // 2])
    cut = open_prepared(packed)
    with pytest.raises(InputError) as e:
        cut.frames(0, 1)
    assert str(e.value).startswith(f"{packed}: frames 0-0 cannot be read: a damaged chunk"), e.value
    if codec == "lz4":  # found by the length check, before c-blosc reads past the chunk's end
        assert f"a blosc chunk of {chunk.stat().st_size} bytes whose header says" in str(e.value), e.value
    assert np.array_equal(cut.frames(1, 3), a.rgb[1:3])
