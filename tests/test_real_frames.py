"""Preparation on real KITTI files (ORBSFM_REFERENCE_DIR), not only synthetic ones."""

from __future__ import annotations

import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

from orbsfm.core.geometry import scale_intrinsics
from orbsfm.io import kitti_odometry, kitti_raw
from orbsfm.io.store import open_prepared

P0_06 = np.array([[707.0912, 0.0, 601.8873], [0.0, 707.0912, 183.1104], [0.0, 0.0, 1.0]])


def test_prepare_real_odometry_06_gray(reference, tmp_path):
    """Sequence 06, left gray camera: arranged into the native layout, gray -> 3 channels."""
    src_dir = reference / "real_frames" / "kitti_odometry_06_gray"
    seq = tmp_path / "odometry" / "sequences" / "06"
    shutil.copytree(src_dir / "image_0", seq / "image_0")
    shutil.copy(src_dir / "calib.txt", seq / "calib.txt")  # unlabelled P0/P1 rows, as in this copy
    n = len(list((seq / "image_0").glob("*.png")))
    (seq / "times.txt").write_text("".join(f"{i * 0.1036:.6e}\n" for i in range(n)))
    (tmp_path / "odometry" / "poses").mkdir()
    shutil.copy(src_dir / "poses.txt", tmp_path / "odometry" / "poses" / "06.txt")
    out = tmp_path / "06.zarr"
    res = subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", "prepare", "kitti-odometry",
                          "--root", str(tmp_path / "odometry"), "--sequence", "06", "--camera", "0",
                          "--size", "832x256", "--out", str(out)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    p = open_prepared(out)
    assert len(p) == n == 51
    assert p.attrs["original_size"] == [1226, 370]
    assert np.allclose(p.K, scale_intrinsics(P0_06, (1226, 370), (832, 256)))
    assert p.K[0, 0] == pytest.approx(707.0912 * 832 / 1226)
    gray = cv2.imread(str(seq / "image_0" / "000007.png"), cv2.IMREAD_GRAYSCALE)
    frame = p.rgb[7]
    assert np.array_equal(frame[..., 0], frame[..., 2])  # gray repeated to 3 channels
    assert np.array_equal(frame[..., 0], cv2.resize(gray, (832, 256), interpolation=cv2.INTER_AREA))
    # camera 0 is the pose file's own camera: stored poses are the file's rows
    assert np.allclose(p.poses, kitti_odometry.read_poses(src_dir / "poses.txt"))
    assert p.attrs["has_poses"] is True


def test_real_odometry_poses_read_with_the_cam0_convention(reference, tmp_path):
    src_dir = reference / "real_frames" / "kitti_odometry_06_gray"
    poses = kitti_odometry.read_poses(src_dir / "poses.txt")
    assert poses.shape == (51, 4, 4) and np.allclose(poses[0], np.eye(4), atol=1e-9)
    # the car drives forward (+z of camera 0) about 1.2 m a frame at the start
    assert poses[1, 2, 3] == pytest.approx(1.198998)


def test_real_kitti_raw_calibration_and_oxts_read(reference):
    """The official 2011_09_26 calibration through our checks and pykitti's maths."""
    date_dir = reference / "real_frames" / "kitti_raw_2011_09_26_calib_oxts"
    calib = kitti_raw.read_calib_file(date_dir / "calib_cam_to_cam.txt", {"P_rect_02": 12, "R_rect_00": 9})
    assert calib["P_rect_02"][0] == pytest.approx(721.5377)
    packets = kitti_raw.check_oxts(sorted((date_dir / "2011_09_26_drive_0001_sync" / "oxts" / "data").glob("*.txt")))
    assert packets.shape == (1, 30)
    assert np.linalg.norm(packets[0, 8:11]) == pytest.approx(13.173349, abs=1e-6)  # |(vf, vl, vu)|, about 47 km/h
