"""Bad input stops the job with one clear message naming the file, and leaves
no store a later run could take as complete."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

DRIVE = "2011_09_26_drive_0001"


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", *map(str, args)],
                          capture_output=True, text=True)


def _expect_failure(res: subprocess.CompletedProcess, out: Path, path: Path, problem: str) -> None:
    assert res.returncode == 2, res.stderr
    lines = [l for l in res.stderr.splitlines() if "error:" in l]
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert f"error: {path}: {problem}" in lines[0], lines[0]
    assert not out.exists()
    assert not list(out.parent.glob(f".{out.name}.tmp-*"))


@pytest.fixture
def raw(tiny_trees, tmp_path) -> Path:
    root = tmp_path / "kitti_raw"
    shutil.copytree(tiny_trees["kitti_raw"], root)
    return root


@pytest.fixture
def odo(tiny_trees, tmp_path) -> Path:
    root = tmp_path / "kitti_odometry"
    shutil.copytree(tiny_trees["kitti_odometry"], root)
    return root


def _prep_raw(root: Path, out: Path, camera: str = "02"):
    return _run("prepare", "kitti-raw", "--root", root, "--drive", DRIVE, "--camera", camera, "--min-speed", "0",
                "--size", "416x128", "--out", out)


def _prep_odo(root: Path, out: Path):
    return _run("prepare", "kitti-odometry", "--root", root, "--sequence", "00", "--size", "416x128", "--out", out)


def _drive(root: Path) -> Path:
    return root / "2011_09_26" / f"{DRIVE}_sync"


def test_missing_image(raw, tmp_path):
    img = _drive(raw) / "image_02" / "data" / "0000000002.png"
    img.unlink()
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_raw(raw, out), out, img, "image is missing (data lists 4 frames)")


def test_unreadable_image(odo, tmp_path):
    img = odo / "sequences" / "00" / "image_2" / "000001.png"
    img.write_bytes(b"this is not an image")
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_odo(odo, out), out, img, "not a decodable image")


def test_truncated_png_midway_leaves_nothing_behind(raw, tmp_path):
    img = _drive(raw) / "image_02" / "data" / "0000000003.png"  # the last frame: three are already written
    data = img.read_bytes()
    img.write_bytes(data[: len(data) // 2])
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_raw(raw, out), out, img, "truncated PNG")


def test_calibration_without_the_needed_matrix(raw, tmp_path):
    calib = raw / "2011_09_26" / "calib_cam_to_cam.txt"
    calib.write_text("\n".join(l for l in calib.read_text().splitlines() if not l.startswith("P_rect_03")) + "\n")
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_raw(raw, out, camera="03"), out, calib, "has no P_rect_03 entry")


def test_odometry_calibration_without_p2(odo, tmp_path):
    calib = odo / "sequences" / "00" / "calib.txt"
    calib.write_text("\n".join(l for l in calib.read_text().splitlines() if not l.startswith("P2")) + "\n")
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_odo(odo, out), out, calib, "has no P2 matrix")


def test_oxts_line_with_the_wrong_field_count(raw, tmp_path):
    packet = _drive(raw) / "oxts" / "data" / "0000000001.txt"
    packet.write_text(" ".join(packet.read_text().split()[:29]) + "\n")
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_raw(raw, out), out, packet, "OXTS packet has 29 fields, expected 30")


def test_sequence_with_fewer_than_three_frames(odo, tmp_path):
    seq = odo / "sequences" / "00"
    for i in (2, 3):
        (seq / "image_2" / f"{i:06d}.png").unlink()
    times = seq / "times.txt"
    times.write_text("\n".join(times.read_text().splitlines()[:2]) + "\n")
    out = tmp_path / "out.zarr"
    _expect_failure(_prep_odo(odo, out), out, seq, "has 2 frames; a sequence needs at least 3")


def test_root_that_does_not_exist(tmp_path):
    out = tmp_path / "out.zarr"
    missing = tmp_path / "nowhere"
    _expect_failure(_prep_odo(missing, out), out, missing / "sequences" / "00", "sequence folder does not exist")
    _expect_failure(_run("prepare", "vkitti2", "--root", missing, "--scene", "01", "--condition", "clone",
                         "--size", "416x128", "--out", out), out, missing / "Scene01" / "clone",
                    "scene/condition folder does not exist")


def test_a_store_without_its_completion_mark_is_refused(tiny_trees, tmp_path):
    import zarr

    from orbsfm.errors import InputError
    from orbsfm.io.store import open_prepared

    out = tmp_path / "00.zarr"
    assert _prep_odo(tiny_trees["kitti_odometry"], out).returncode == 0
    g = zarr.open_group(str(out), mode="r+")
    g.attrs["complete"] = False  # as if the writer had died before its last step
    with pytest.raises(InputError, match="prepared store is incomplete"):
        open_prepared(out)
