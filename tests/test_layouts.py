"""The synthetic trees are real native layouts: pykitti reads them, and the
geometry proof pins the pose and intrinsics conventions for every layout."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import TINY_FRAMES
from reference_geometry import photometric_check, relative_pose
from orbsfm.io import kitti_odometry, kitti_raw, vkitti2
from orbsfm.io.images import read_depth_png, read_rgb
from orbsfm.synth import layouts, rig


def _proof(src, depth_paths, depth_scale, invalid=(0,)):
    """MAE of warping frame t+1 into t with rendered depth and GT pose, per pair."""
    out = []
    for t in range(len(src.frames) - 1):
        a, b = read_rgb(src.frames[t]), read_rgb(src.frames[t + 1])
        da = read_depth_png(depth_paths[t], depth_scale, invalid)
        db = read_depth_png(depth_paths[t + 1], depth_scale, invalid)
        err, used = photometric_check(a, da, b, db, relative_pose(src.poses[t], src.poses[t + 1]), src.K)
        assert used > 0.3, f"only {used:.0%} of pixels usable"
        out.append(err)
    return np.array(out)


def test_pykitti_reads_the_synthetic_raw_drive(tiny_trees):
    import pykitti

    data = pykitti.raw(str(tiny_trees["kitti_raw"]), "2011_09_26", "0001")
    assert len(data) == TINY_FRAMES
    assert len(data.cam2_files) == len(data.cam3_files) == TINY_FRAMES
    assert np.asarray(data.get_cam2(0)).shape == (375, 1242, 3)
    assert np.allclose(data.calib.K_cam2, rig.intrinsics())
    assert data.calib.b_rgb == pytest.approx(abs(rig.CAMERA_X_OFFSET[2] - rig.CAMERA_X_OFFSET[3]))
    # OXTS poses (through pykitti's Mercator maths) reproduce the IMU trajectory we rendered
    drive = layouts.make_drive(11, TINY_FRAMES)
    T_imu = layouts.imu_poses_world(drive)
    ours = np.stack([np.linalg.inv(T_imu[0]) @ T for T in T_imu])
    theirs = np.stack([np.linalg.inv(data.oxts[0].T_w_imu) @ o.T_w_imu for o in data.oxts])
    assert np.abs(ours - theirs).max() < 1e-6
    # timestamps at 10 Hz
    dt = np.diff([t.timestamp() for t in data.timestamps])
    assert np.allclose(dt, 0.1, atol=1e-6)


def test_pykitti_reads_the_synthetic_odometry_sequence(tiny_trees):
    import pykitti

    data = pykitti.odometry(str(tiny_trees["kitti_odometry"]), "00")
    assert len(data) == TINY_FRAMES and len(data.poses) == TINY_FRAMES
    assert np.allclose(data.poses[0], np.eye(4), atol=1e-9)
    assert np.allclose(data.calib.K_cam2, rig.intrinsics())
    ours = kitti_odometry.read_sequence(tiny_trees["kitti_odometry"], "00", camera=2)
    # our camera-2 poses are pykitti's camera-0 poses moved by the P2 baseline
    T2 = np.eye(4)
    T2[0, 3] = data.calib.P_rect_20[0, 3] / data.calib.P_rect_20[0, 0]
    assert np.allclose(ours.poses, np.stack(data.poses) @ np.linalg.inv(T2), atol=1e-9)


def test_geometry_proof_kitti_raw_both_cameras(tiny_trees):
    for cam in ("02", "03"):
        src = kitti_raw.read_drive(tiny_trees["kitti_raw"], "2011_09_26_drive_0001", cam)
        drive_dir = tiny_trees["kitti_raw"] / "2011_09_26" / "2011_09_26_drive_0001_sync"
        depth = [drive_dir / "proj_depth" / "groundtruth" / f"image_{cam}" / f"{i}.png" for i in src.frame_ids]
        err = _proof(src, depth, 256.0)
        assert err.max() < 0.02, (cam, err)


def test_geometry_proof_kitti_odometry(tiny_trees):
    src = kitti_odometry.read_sequence(tiny_trees["kitti_odometry"], "00", camera=2)
    seq = tiny_trees["kitti_odometry"] / "sequences" / "00"
    err = _proof(src, [seq / "depth_2" / f"{i}.png" for i in src.frame_ids], 256.0)
    assert err.max() < 0.02, err


def test_geometry_proof_vkitti2(tiny_trees):
    src = vkitti2.read_scene(tiny_trees["vkitti2"], "01", "clone")
    err = _proof(src, src.depth_frames, vkitti2.DEPTH_SCALE, invalid=(65535,))
    assert err.max() < 0.02, err
    assert np.allclose(src.K, layouts.vkitti2_intrinsics(rig.NATIVE_SIZE))


def test_geometry_proof_fails_with_a_wrong_pose(tiny_trees):
    """The proof can fail: a 2 degree yaw error breaks it."""
    src = kitti_odometry.read_sequence(tiny_trees["kitti_odometry"], "00", camera=2)
    seq = tiny_trees["kitti_odometry"] / "sequences" / "00"
    a, b = read_rgb(src.frames[0]), read_rgb(src.frames[1])
    da = read_depth_png(seq / "depth_2" / "000000.png", 256.0)
    db = read_depth_png(seq / "depth_2" / "000001.png", 256.0)
    T = relative_pose(src.poses[0], src.poses[1])
    good, _ = photometric_check(a, da, b, db, T, src.K)
    bad, _ = photometric_check(a, da, b, db, rig.rigid(rig.rot("y", np.radians(2)), np.zeros(3)) @ T, src.K)
    assert bad > 2 * good and bad > 0.02


def test_vkitti2_conditions_share_geometry_but_not_colour(tiny_trees):
    clone = vkitti2.read_scene(tiny_trees["vkitti2"], "01", "clone")
    fog = vkitti2.read_scene(tiny_trees["vkitti2"], "01", "fog")
    assert np.allclose(clone.poses, fog.poses)
    a, b = read_rgb(clone.frames[0]).astype(float), read_rgb(fog.frames[0]).astype(float)
    assert np.abs(a - b).mean() > 10
    # fog is depth-dependent: far pixels move towards the haze colour more than near ones
    depth = read_depth_png(clone.depth_frames[0], vkitti2.DEPTH_SCALE, (65535,))
    near, far = depth < 10, (depth > 40) & np.isfinite(depth)
    assert np.abs(a - b)[far].mean() > np.abs(a - b)[near].mean()


def test_synthetic_oxts_packets_parse_like_real_ones(tiny_trees, reference):
    real = (reference / "real_frames" / "kitti_raw_2011_09_26_calib_oxts" / "2011_09_26_drive_0001_sync"
            / "oxts" / "data" / "0000000000.txt").read_text().split()
    ours = (tiny_trees["kitti_raw"] / "2011_09_26" / "2011_09_26_drive_0001_sync" / "oxts" / "data"
            / "0000000000.txt").read_text().split()
    assert len(real) == len(ours) == 30
    for r, o in zip(real, ours):
        assert ("." in r or "e" in r) == ("." in o or "e" in o), (r, o)  # floats where floats, ints where ints
    ours_all = kitti_raw.check_oxts(sorted((tiny_trees["kitti_raw"] / "2011_09_26" / "2011_09_26_drive_0001_sync"
                                            / "oxts" / "data").glob("*.txt")))
    assert 48 < ours_all[0, 0] < 50 and 8 < ours_all[0, 1] < 9  # Karlsruhe, like KITTI
    # the timestamps parse like the real ones
    stamps = kitti_raw.parse_timestamps(reference / "real_frames" / "kitti_raw_2011_09_26_calib_oxts"
                                        / "2011_09_26_drive_0001_sync" / "oxts" / "timestamps.txt", expected=None)
    assert stamps[1] == pytest.approx(0.109958171, abs=1e-9)


def test_synthetic_stops_are_what_static_frame_removal_removes():
    """A 60-frame synthetic drive (the demo's length) halts; its OXTS speed says so,
    and the speed rule drops the standing frames and keeps the moving ones."""
    from orbsfm.core.splits import moving_frames

    drive = layouts.make_drive(rig.derived_seed(0, "kitti_raw", "2011_09_26_drive_0001"), 60)
    packets = layouts.oxts_packets(drive)
    speed = np.linalg.norm(packets[:, 8:11], axis=1)
    stopped = np.flatnonzero(speed == 0)
    assert len(stopped) >= 10  # at least a second standing still
    keep = set(moving_frames(speed, drive.times, 1.0).tolist())
    standing = {i for i in range(1, 60) if speed[i] == 0 and speed[i - 1] == 0}
    fast = {i for i in range(1, 60) if speed[i] >= 1.0 and speed[i - 1] >= 1.0}
    assert len(standing) >= 9
    assert not keep & standing
    assert fast <= keep


def test_synth_all_renders_what_a_config_describes(tmp_path):
    """`orbsfm synth all` (by hand, no Snakemake) writes every configured tree."""
    import shutil
    import subprocess
    import sys

    import yaml

    from conftest import REPO

    shutil.copytree(REPO / "config", tmp_path / "config")
    cfg = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    cfg["synthetic"].update({"native_size": [310, 94],
                             "kitti_raw": {"date": "2011_09_26", "drives": ["0001"], "frames": 3},
                             "kitti_odometry": {"sequences": ["04"], "frames": 3},
                             "vkitti2": {"scenes": ["02"], "conditions": ["clone", "sunset"], "frames": 3}})
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    res = subprocess.run([sys.executable, "-m", "orbsfm.cli.main", "-q", "synth", "all", "--config", "c.yaml"],
                         cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    syn = tmp_path / "data" / "synthetic"
    assert len(list((syn / "kitti_raw/2011_09_26/2011_09_26_drive_0001_sync/image_03/data").glob("*.png"))) == 3
    src = kitti_odometry.read_sequence(syn / "kitti_odometry", "04", 2)
    assert len(src.frames) == 3 and read_rgb(src.frames[0]).shape == (94, 310, 3)
    assert np.allclose(src.K, rig.intrinsics((310, 94)))
    assert len(vkitti2.read_scene(syn / "vkitti2", "02", "sunset").frames) == 3


def test_rig_and_world_agree_on_the_camera_height():
    from orbsfm.synth import scene as world

    assert rig.CAMERA_HEIGHT_M == world.CAMERA_HEIGHT_M
    drive = layouts.make_drive(11, 3)
    cams = layouts.camera_poses_kitti_raw(drive, 0)
    assert -cams[:, 1, 3] == pytest.approx(np.full(3, rig.CAMERA_HEIGHT_M), abs=0.02)  # y is down
