"""The synthetic world's effects (exposure, sensor noise, suspension): each exactly known to the
ground truth, each off at 0 with the render bit for bit unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from reference_geometry import photometric_check, relative_pose
from orbsfm.io import kitti_odometry, kitti_raw
from orbsfm.io.images import read_depth_png, read_rgb
from orbsfm.synth import layouts
from orbsfm.synth.effects import Effects, apply_photometric, body_motion, body_transforms, exposure_gains

SIZE = (414, 125)  # a third of KITTI's: the proof stays exact, the render 9x cheaper
FRAMES = 4


@pytest.fixture(scope="module")
def shaken(tmp_path_factory):
    """Odometry 00 rendered twice from one route: clean, and with a strong suspension."""
    root = tmp_path_factory.mktemp("effects")
    body = Effects(suspension=3.0, heave=0.08, bump_every_m=2.0)
    out = {}
    for name, eff in (("clean", Effects()), ("shaken", body)):
        layouts.write_kitti_odometry(root / name, "00", layouts.make_drive(12, FRAMES, effects=eff), SIZE)
        out[name] = kitti_odometry.read_sequence(root / name, "00", camera=2)
    return root, out, body


def test_effects_off_change_nothing():
    a, b = layouts.make_drive(12, 3), layouts.make_drive(12, 3, effects=Effects())
    assert np.array_equal(a.vehicle_to_world, b.vehicle_to_world) and b.gains is None
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    assert apply_photometric(rgb, Effects(), 1, 0, 1.0) is rgb


def test_exposure_is_a_known_gain_per_frame():
    eff = Effects(exposure=0.1)
    g = exposure_gains(eff, 5, 4000)
    assert np.array_equal(g, exposure_gains(eff, 5, 4000)) and not np.array_equal(g, exposure_gains(eff, 6, 4000))
    logs = np.log(g)
    assert abs(logs.std() - 0.1) < 0.02  # a long walk's spread is its amplitude
    assert np.corrcoef(logs[:-1], logs[1:])[0, 1] > 0.85  # smooth: exp(-0.1) = 0.905 frame to frame
    rgb = np.full((8, 8, 3), 100, np.uint8)
    assert (apply_photometric(rgb, eff, 5, 0, 1.2) == 120).all()  # no noise: exactly the gain, rounded


def test_sensor_noise_has_its_standard_deviation_and_is_seeded_by_frame_and_camera():
    eff = Effects(noise=3.0)
    rgb = np.full((200, 200, 3), 128, np.uint8)
    a = apply_photometric(rgb, eff, 5, 0, 1.0).astype(float) - 128
    assert abs(a.std() - 3.0) < 0.05 and abs(a.mean()) < 0.05
    assert np.array_equal(apply_photometric(rgb, eff, 5, 0, 1.0), apply_photometric(rgb, eff, 5, 0, 1.0))
    assert not np.array_equal(apply_photometric(rgb, eff, 5, 1, 1.0), apply_photometric(rgb, eff, 5, 0, 1.0))
    assert not np.array_equal(apply_photometric(rgb, eff, 5, 0, 1.0, camera=3), apply_photometric(rgb, eff, 5, 0, 1.0))


def test_body_motion_is_still_when_the_car_stands_and_signs_follow_the_frames():
    eff = Effects(suspension=2.0, heave=0.05)
    pos = np.zeros((6, 2))
    pos[3:, 1] = np.arange(3) * 1.0 + 1.0
    pos[:3, 1] = [0.0, 0.5, 1.0]
    pos[3] = pos[2]  # frames 2 and 3 at the same place: the body does not move between them
    m = body_motion(eff, 7, pos)
    assert np.array_equal(m[2], m[3]) and np.abs(m).max() > 0
    assert np.abs(m[:, :2]).max() < np.radians(2.0) * 1.5 and np.abs(m[:, 2]).max() < 0.05 * 1.5
    T = body_transforms(np.array([[np.radians(10), 0.0, 0.0], [0.0, np.radians(10), 0.0], [0.0, 0.0, 0.1]]))
    assert T[0, 1, 2] > 0  # pitch: the forward axis tips down (+y)
    assert T[1, 1, 0] > 0  # roll: the right axis tips down
    assert T[2, 1, 3] == pytest.approx(-0.1)  # heave: up is -y


def test_a_shaken_route_has_six_degrees_of_freedom_and_the_warp_proof_holds(shaken):
    root, seqs, body = shaken
    clean, shook = seqs["clean"].poses, seqs["shaken"].poses
    # the same route on the ground, a body that pitches, rolls and heaves over it
    assert np.abs(clean[:, 1, 3]).max() < 1e-9  # flat road, no heave: camera height constant
    assert np.abs(shook[:, 1, 3] - shook[0, 1, 3]).max() > 0.005
    up = shook[:, :3, 1]  # the camera's down axis in the first camera's frame
    assert np.degrees(np.arccos(np.clip(up[:, 1], -1, 1))).max() > 0.3
    for t in range(FRAMES - 1):
        a, b = read_rgb(seqs["shaken"].frames[t]), read_rgb(seqs["shaken"].frames[t + 1])
        d = root / "shaken" / "sequences" / "00" / "depth_2"
        da, db = read_depth_png(d / f"{t:06d}.png", 256.0), read_depth_png(d / f"{t + 1:06d}.png", 256.0)
        err, used = photometric_check(a, da, b, db, relative_pose(shook[t], shook[t + 1]), seqs["shaken"].K)
        assert used > 0.3 and err < 0.03, (t, err)
        # and the clean route's pose would not do: the proof can tell the shake
        bad, _ = photometric_check(a, da, b, db, relative_pose(clean[t], clean[t + 1]), seqs["shaken"].K)
        assert bad > err


def _imu_poses_and_pykittis(drive, root):
    """The drive's IMU poses relative to the first, from the drive and as pykitti reads them back
    from the drive written under ``root``: two (N, 4, 4)."""
    import pykitti

    layouts.write_kitti_raw_calib(root / "2011_09_26", SIZE)
    layouts.write_kitti_raw_drive(root / "2011_09_26" / "2011_09_26_drive_0001_sync", drive, SIZE, cameras=(2,))
    data = pykitti.raw(str(root), "2011_09_26", "0001")
    T_imu = layouts.imu_poses_world(drive)
    ours = np.stack([np.linalg.inv(T_imu[0]) @ T for T in T_imu])
    return ours, np.stack([np.linalg.inv(data.oxts[0].T_w_imu) @ o.T_w_imu for o in data.oxts])


def test_oxts_packets_carry_the_pitch_and_roll(tmp_path):
    eff = Effects(suspension=2.0, heave=0.05, bump_every_m=2.0)
    drive = layouts.make_drive(11, 6, effects=eff)
    packets = layouts.oxts_packets(drive)
    assert np.abs(packets[:, 3]).max() > 1e-3 and np.abs(packets[:, 4]).max() > 1e-3  # roll, pitch
    assert np.abs(layouts.oxts_packets(layouts.make_drive(11, 6))[:, 3:5]).max() < 1e-9
    # and pykitti reads the drive's IMU trajectory back, shake included
    ours, theirs = _imu_poses_and_pykittis(drive, tmp_path)
    assert np.abs(ours - theirs).max() < 1e-6
    assert kitti_raw.read_drive(tmp_path, "2011_09_26_drive_0001", "02").poses.shape == (6, 4, 4)


def test_the_effects_knobs_are_checked():
    from orbsfm.errors import InvalidValueError

    with pytest.raises(InvalidValueError, match="noise must be >= 0"):
        Effects(noise=-1)
    with pytest.raises(InvalidValueError, match=r"unknown key\(s\) \['shutter'\]"):
        Effects.from_mapping({"shutter": 1})


# ---- traffic
@pytest.fixture(scope="module")
def busy(tmp_path_factory):
    """Odometry 00 with four vehicles that drive, and its dynamic masks."""
    root = tmp_path_factory.mktemp("traffic")
    drive = layouts.make_drive(12, 8, effects=Effects(traffic=4))
    layouts.write_kitti_odometry(root, "00", drive, SIZE)
    return root, drive, kitti_odometry.read_sequence(root, "00", camera=2)


def test_traffic_moves_boxes_in_straight_lines_and_never_touches_the_ego(busy):
    _, drive, _ = busy
    tr = drive.traffic
    assert len(tr.indices) == 4 and set(tr.kinds) <= {"oncoming", "crossing", "leaving", "lead"}
    for i, t in enumerate(drive.times):
        w = drive.world_at(i)
        moved = w.boxes[tr.indices] - tr.start_boxes
        d = tr.velocity * np.maximum(t - tr.start, 0)[:, None]
        assert np.allclose(moved[:, [0, 2, 3, 5]], np.concatenate([d, d], axis=1)) and np.all(moved[:, [1, 4]] == 0)
        assert np.allclose(w.tex_offset[tr.indices], tr.start_offsets - d)  # the paint moves with the car
        cam = drive.vehicle_to_world[i][:3, 3]  # the ego's reference point, on the ground
        assert not w.points_in_boxes(np.array([[cam[0], -0.5, cam[2]]]), margin=0.9)[0]
    static = np.setdiff1d(np.arange(len(drive.world.boxes)), tr.indices)
    assert np.array_equal(drive.world_at(5).boxes[static], drive.world.boxes[static])


def test_the_dynamic_mask_is_where_a_mover_is_nearest_and_the_warp_proof_holds_outside_it(busy):
    root, drive, seq = busy
    masks = [read_rgb(root / "sequences" / "00" / "dynamic_2" / f"{i:06d}.png") for i in range(len(seq.frames))]
    masks = [m[..., 0] > 127 for m in masks]
    assert sum(m.sum() for m in masks) > 200, "no mover in view"
    worst_static, worst_all = 0.0, 0.0
    for t in range(len(seq.frames) - 1):
        a, b = read_rgb(seq.frames[t]), read_rgb(seq.frames[t + 1])
        d = root / "sequences" / "00" / "depth_2"
        da, db = read_depth_png(d / f"{t:06d}.png", 256.0), read_depth_png(d / f"{t + 1:06d}.png", 256.0)
        T = relative_pose(seq.poses[t], seq.poses[t + 1])
        moving = masks[t] | masks[t + 1]
        err, _ = photometric_check(a, np.where(moving, np.inf, da), b, db, T, seq.K)
        worst_static = max(worst_static, err)
        if moving.sum() > 50:  # the movers themselves break the static-world warp
            on, _ = photometric_check(a, np.where(moving, da, np.inf), b, db, T, seq.K)
            worst_all = max(worst_all, on)
    assert worst_static < 0.02, worst_static
    assert worst_all > 2 * worst_static, (worst_all, worst_static)


def test_every_layout_writes_the_dynamic_mask_and_none_without_traffic(tmp_path):
    drive = layouts.make_drive(13, 3, stops=False, effects=Effects(traffic=2))
    layouts.write_vkitti2_scene(tmp_path / "Scene01", drive, ["clone", "fog"], SIZE)
    for cond in ("clone", "fog"):
        files = sorted((tmp_path / "Scene01" / cond / "frames" / "dynamic" / "Camera_0").iterdir())
        assert [f.name for f in files] == [f"dynamic_{i:05d}.png" for i in range(3)]
    layouts.write_kitti_raw_drive(tmp_path / "raw_sync", drive, SIZE, cameras=(2,))
    assert len(list((tmp_path / "raw_sync" / "dynamic" / "image_02").iterdir())) == 3
    layouts.write_kitti_odometry(tmp_path / "odo", "00", layouts.make_drive(13, 3), SIZE)
    assert not (tmp_path / "odo" / "sequences" / "00" / "dynamic_2").exists()


def test_prepare_keeps_the_dynamic_mask_resized_and_its_share_per_frame(busy, tmp_path):
    from orbsfm.io.store import open_prepared
    from orbsfm.prepare.stage import prepare_sequence

    root, _, seq = busy
    assert seq.dynamic_frames is not None and seq.sources["dynamic"].endswith("dynamic_2")
    prepare_sequence(seq, tmp_path / "00.zarr", (138, 42), progress=False)
    store = open_prepared(tmp_path / "00.zarr")
    native = [read_rgb(p)[..., 0] > 127 for p in seq.dynamic_frames]
    assert np.allclose(store.dynamic_fraction, [m.mean() for m in native])  # exact shares, per native frame
    assert store.dynamic.shape == (len(native), 42, 138) and store.attrs["has_dynamic"]
    # the 3x smaller mask covers about the same share (area-averaged, then > 0.5)
    small = store.dynamic[:].reshape(len(native), -1).mean(axis=1)
    assert np.allclose(small, store.dynamic_fraction, atol=0.01)


def test_a_tree_without_masks_prepares_none(shaken, tmp_path):
    from orbsfm.io.store import open_prepared
    from orbsfm.prepare.stage import prepare_sequence

    _, seqs, _ = shaken
    assert seqs["clean"].dynamic_frames is None and "dynamic" not in seqs["clean"].sources
    prepare_sequence(seqs["clean"], tmp_path / "00.zarr", (138, 42), progress=False)
    store = open_prepared(tmp_path / "00.zarr")
    assert store.dynamic is None and store.dynamic_fraction is None and not store.attrs["has_dynamic"]


def test_a_moving_sun_relights_the_walls_by_their_orientation_and_leaves_the_road():
    from orbsfm.synth import rig
    from orbsfm.synth.render import GROUND, NEG_X, POS_X, POS_Z, NEG_Z, face_factors, render, shade

    assert np.array_equal(face_factors("clone", 0.0), face_factors("clone"))
    f = face_factors("clone", 40.0)
    assert np.allclose(f[GROUND], face_factors("clone")[GROUND])  # the ground faces up: only the elevation counts
    assert not np.allclose(f[[POS_X, NEG_X, POS_Z, NEG_Z]], face_factors("clone")[[POS_X, NEG_X, POS_Z, NEG_Z]])
    drive = layouts.make_drive(12, 11, effects=Effects(sun_drift=4.0))
    assert drive.sun_shift(10) == pytest.approx(4.0)  # 1 s at 4 degrees a second
    T = layouts.camera_poses_odometry(drive)[10]
    r = render(drive.world, rig.intrinsics(SIZE), T, *SIZE)
    moved, still = shade(r, "clone", drive.sun_shift(10)), shade(r, "clone")
    road = r.normal_class == GROUND
    walls = np.isin(r.normal_class, (POS_X, NEG_X, POS_Z, NEG_Z))
    assert np.array_equal(moved[road], still[road]) and (moved[walls] != still[walls]).mean() > 0.5


def test_low_texture_paints_a_share_of_the_walls_plain():
    from orbsfm.synth.city import make_world
    from orbsfm.synth.effects import plain_walls
    from orbsfm.synth.scene import KIND_BUILDING

    w = make_world(3)
    assert plain_walls(w, Effects(), 3) is w
    half = plain_walls(w, Effects(low_texture=0.5), 3)
    walls = w.kind == KIND_BUILDING
    plain = half.side_tex == len(w.textures)
    assert abs(plain[walls].mean() - 0.5) < 0.1 and not plain[~walls].any()
    img = half.textures[-1].levels[0].astype(float)
    assert img.std(axis=(0, 1)).max() < 0.03 * 255 and w.textures[1].levels[0].std() > 5 * img.std()


def test_repetitive_walls_repeat_one_tile_exactly_beside_the_plain_ones():
    from orbsfm.errors import InvalidValueError
    from orbsfm.synth.city import make_world
    from orbsfm.synth.effects import plain_walls
    from orbsfm.synth.scene import KIND_BUILDING

    w = make_world(3)
    plain_only = plain_walls(w, Effects(low_texture=0.3), 3)
    both = plain_walls(w, Effects(low_texture=0.3, repetitive=0.4), 3)
    walls = w.kind == KIND_BUILDING
    plain, rep = both.side_tex == len(w.textures), both.side_tex == len(w.textures) + 1
    assert np.array_equal(plain, plain_only.side_tex == len(w.textures))  # the plain walls stay where they were
    assert abs(rep[walls].mean() - 0.4) < 0.1 and not (plain & rep).any() and not rep[~walls].any()
    img = both.textures[-1].levels[0]
    assert np.array_equal(img[:16, :16], img[16:32, 32:48])  # one 16-texel tile, repeated to the bit
    assert img.astype(float).std() > 20  # a pattern with contrast, not a plain wall
    with pytest.raises(InvalidValueError, match="at most 1"):
        Effects(low_texture=0.6, repetitive=0.5)


def test_evaluate_splits_the_rpe_by_the_stores_moving_vehicle_frames(busy, tmp_path, capsys):
    import json

    from orbsfm.cli.main import main
    from orbsfm.io.store import open_prepared
    from orbsfm.prepare.stage import prepare_sequence

    root, _, seq = busy
    prepare_sequence(seq, tmp_path / "00.zarr", (138, 42), progress=False)
    gt = root / "poses" / "00.txt"
    assert main(["evaluate", "--gt", str(gt), "--pred", str(gt), "--lengths", "5", "--json",
                 "--store", str(tmp_path / "00.zarr")]) == 0
    split = json.loads(capsys.readouterr().out)["dynamic_split"]
    share = open_prepared(tmp_path / "00.zarr").dynamic_fraction
    flagged = int((share[:-1] >= split["share_threshold"]).sum())
    assert split["pairs"] == [flagged, len(share) - 1 - flagged] and flagged > 0
    assert all(v is None or v < 1e-9 for v in split["rpe_trans_m"])  # the truth against itself


# ---- grades
def test_the_terrain_keeps_its_slope_and_height_bounds_and_the_ray_hits_lie_on_it():
    from orbsfm.synth.terrain import MAX_HEIGHT_M, make_terrain

    assert make_terrain(3, 0.0) is None
    ter = make_terrain(3, 0.06)
    assert ter.max_slope == pytest.approx(0.06) and ter.max_height <= MAX_HEIGHT_M
    x, z = np.meshgrid(np.linspace(-200, 200, 401), np.linspace(-200, 200, 401))
    gx, gz = ter.gradient(x, z)
    slope = np.hypot(gx, gz)
    assert 0.03 < slope.max() <= 0.06 + 1e-12
    # the gradient is the height's: central differences agree
    e = 1e-4
    assert np.abs((ter.height(x + e, z) - ter.height(x - e, z)) / (2 * e) - gx).max() < 1e-7
    h = ter.height(x, z)
    assert 0.3 < np.abs(h).max() <= ter.max_height
    # rays from a camera 1.65 m over the ground: each hit is on the surface (y = -h), the first one
    cam = np.array([5.0, -(ter.height(5.0, 7.0) + 1.65), 7.0])
    rng = np.random.default_rng(0)
    D = [rng.uniform(-1, 1, (40, 50)), rng.uniform(-0.3, 0.4, (40, 50)), np.ones((40, 50))]
    t = ter.intersect(cam, D).astype(np.float64)
    hit = np.isfinite(t)
    assert 0.4 < hit.mean() < 1 and not hit[D[1] <= 0].any()
    px, py, pz = (cam[k] + t[hit] * D[k][hit] for k in range(3))
    assert np.abs(py + ter.height(px, pz)).max() < 1e-3  # on the surface (float32 t)
    # no earlier crossing: the ray is above the ground all the way to its hit
    for frac in (0.25, 0.5, 0.75, 0.95):
        s = frac * t[hit]
        qx, qy, qz = (cam[k] + s * D[k][hit] for k in range(3))
        assert (qy + ter.height(qx, qz) < 0).all()


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """Odometry 00 on a 6 % terrain: a route that climbs or descends, with its depth maps."""
    root = tmp_path_factory.mktemp("grades")
    eff = Effects(grade=0.06)
    layouts.write_kitti_odometry(root, "00", layouts.make_drive(12, FRAMES, effects=eff), SIZE)
    return root, kitti_odometry.read_sequence(root, "00", camera=2)


def test_a_graded_route_changes_height_and_pitch_and_the_warp_proof_holds(graded, shaken):
    from orbsfm.synth.terrain import grade_motion, make_terrain

    root, seq = graded
    clean = shaken[1]["clean"].poses
    drive = layouts.make_drive(12, 30, effects=Effects(grade=0.06))
    flat = layouts.make_drive(12, 30)
    # the vehicle's height is the ground's under it, its tilt the slope's
    T, F = drive.vehicle_to_world, flat.vehicle_to_world
    ground = drive.world.terrain.height(F[:, 0, 3], F[:, 2, 3])
    assert np.abs(-T[:, 1, 3] - ground).max() < 1e-9 and np.ptp(ground) > 0.05
    fwd = T[:, :3, 2]  # the vehicle's forward axis: it climbs where the ground rises
    climb = -np.diff(ground) / np.linalg.norm(np.diff(F[:, [0, 2], 3], axis=0), axis=1).clip(1e-9)
    moving = np.linalg.norm(np.diff(F[:, [0, 2], 3], axis=0), axis=1) > 0.2
    assert np.corrcoef(fwd[1:, 1][moving], climb[moving])[0, 1] > 0.9
    m = grade_motion(make_terrain(12, 0.06), np.zeros((2, 2)), np.array([0.0, np.pi / 2]))
    assert np.abs(m[:, :2]).max() <= np.arctan(0.06) + 1e-12
    # the warp proof holds under the graded poses, and the flat route's poses would not do
    d = root / "sequences" / "00" / "depth_2"
    for t in range(FRAMES - 1):
        a, b = read_rgb(seq.frames[t]), read_rgb(seq.frames[t + 1])
        da, db = read_depth_png(d / f"{t:06d}.png", 256.0), read_depth_png(d / f"{t + 1:06d}.png", 256.0)
        err, used = photometric_check(a, da, b, db, relative_pose(seq.poses[t], seq.poses[t + 1]), seq.K)
        assert used > 0.3 and err < 0.03, (t, err)
        bad, _ = photometric_check(a, da, b, db, relative_pose(clean[t], clean[t + 1]), seq.K)
        assert bad > err


def test_a_bump_and_grade_route_starts_level_and_climbs_what_the_rolling_ground_does_not():
    """The test routes (100 frames) on their seeds' rolling 4 % ground gain -0.60, -0.007 and +0.38 m
    in the first camera's frame (8002's 7 mm a climb no tolerance in % can score); laid on the
    bump-and-grade ground each starts level (the bumps alone under it) and gains 0.24-0.41 m,
    slopes within the grade; with no grade, ``climb`` changes nothing."""
    from orbsfm.synth.terrain import climbing_terrain

    def gain(drive) -> float:
        T = layouts.camera_poses_odometry(drive)
        return float(-(np.linalg.inv(T[0]) @ T[-1])[1, 3])  # up the first camera's -y

    eff = Effects(grade=0.04)
    seeds = (8001, 8002, 8006)
    rolling = [gain(layouts.make_drive(s, 100, effects=eff)) for s in seeds]
    climbing = [layouts.make_drive(s, 100, effects=eff, climb=True) for s in seeds]
    assert rolling == pytest.approx([-0.599, -0.007, 0.384], abs=1e-3)
    assert [gain(d) for d in climbing] == pytest.approx([0.240, 0.406, 0.400], abs=1e-3)
    for drive in climbing:
        assert drive.world.terrain.max_slope == pytest.approx(0.04)
        tilt = np.degrees(np.arccos(drive.vehicle_to_world[0][1, 1]))
        assert tilt < np.degrees(np.arctan(0.25 * 0.04)) + 1e-9  # level but for the bumps
    # the climbing wave's trough (level, the ground rising ahead) lies under the start, whichever way it heads
    for heading in (0.0, 1.0, -2.5):
        t = climbing_terrain(8001, 0.04, np.array([3.0, -4.0]), heading)
        main = t.amplitude[0] * np.cos(t.wave[0] @ [3.0, -4.0] + t.phase[0]) * t.wave[0]  # its gradient there
        assert np.abs(main).max() < 1e-12
        ahead = np.array([3.0, -4.0]) + 10.0 * np.array([np.sin(heading), np.cos(heading)])
        assert t.amplitude[0] * np.sin(t.wave[0] @ ahead + t.phase[0]) > -t.amplitude[0] + 0.02  # a trough, not a crest
    flat = layouts.make_drive(8001, 20, climb=True)
    assert np.array_equal(flat.vehicle_to_world, layouts.make_drive(8001, 20).vehicle_to_world)


def test_oxts_packets_carry_the_climb_and_pykitti_reads_it_back(tmp_path):
    packets = layouts.oxts_packets(layouts.make_drive(11, 30, effects=Effects(grade=0.08)))
    assert np.ptp(packets[:, 2]) > 0.05  # the altitude changes along the route
    ours, theirs = _imu_poses_and_pykittis(layouts.make_drive(11, 6, effects=Effects(grade=0.08)), tmp_path)
    assert np.abs(ours - theirs).max() < 1e-6
    assert np.abs(theirs[:, 2, 3]).max() > 1e-4  # pykitti's z (up) moves: the climb is in the packets


# ---- motion blur
def test_motion_blur_averages_the_exposure_and_leaves_a_standing_camera_sharp():
    from orbsfm.errors import InvalidValueError
    from orbsfm.synth.effects import BLUR_SAMPLES, exposure_offsets

    sharp, blurred = layouts.make_drive(12, 60), layouts.make_drive(12, 60, effects=Effects(blur=0.05))
    T = layouts.camera_poses_odometry(sharp)
    assert len(sharp.exposure(T[5], 5)) == 1 and np.array_equal(sharp.exposure(T[5], 5)[0][1], T[5])
    offsets = exposure_offsets(blurred.effects)
    assert len(offsets) == BLUR_SAMPLES and offsets[BLUR_SAMPLES // 2] == 0 and np.ptp(offsets) == pytest.approx(0.05 * (BLUR_SAMPLES - 1) / BLUR_SAMPLES)
    moving = 5 + int(np.argmax(sharp.speed[5:] > 3.0))  # inside the route: no end to hold the camera
    samples = blurred.exposure(T[moving], moving)
    assert np.array_equal(samples[BLUR_SAMPLES // 2][1], T[moving])  # the frame's own pose: the truth's
    centres = np.array([s[1][:3, 3] for s in samples])
    travelled = np.linalg.norm(centres[-1] - centres[0])
    assert travelled == pytest.approx(sharp.speed[moving] * np.ptp(offsets), rel=0.1)  # the camera moves during the exposure
    ra, a = layouts._render(sharp, T[moving], SIZE, moving)
    rb, b = layouts._render(blurred, T[moving], SIZE, moving)
    assert np.array_equal(ra.depth, rb.depth)  # depth and masks: the frame's own time
    grad = [np.abs(np.diff(x.astype(float), axis=1)).mean() for x in (a, b)]
    assert grad[1] < 0.99 * grad[0]  # blurred: less fine detail (the camera moves during the exposure)
    # each time of the exposure against its own render (exact): the frame's image moved with the
    # true 3-D motion is closer to it than the frame's image as it stands, at the stored scale
    import cv2

    from orbsfm.synth.render import render, shade

    K = layouts.rig.intrinsics(SIZE)
    world = blurred.world_at(moving)
    r0 = render(world, K, T[moving], *SIZE)
    sharp_rgb = shade(r0, "clone", 0.0)
    small = lambda x: cv2.resize(x.astype(np.float32), (SIZE[0] // 4, SIZE[1] // 4), interpolation=cv2.INTER_AREA)
    for w, T_s, sun in (samples[0], samples[-1]):
        exact = small(shade(render(w, K, T_s, *SIZE), "clone", sun))
        moved = small(layouts._sample_view(sharp_rgb, r0, K, T[moving], world, w, T_s))
        assert np.abs(moved - exact).mean() < 0.7 * np.abs(small(sharp_rgb) - exact).mean()
    # vehicles that drive carry their pixels: on them the moved image is 3x closer than the frame's
    busy = layouts.make_drive(12, 60, effects=Effects(blur=0.05, traffic=4))
    world = busy.world_at(moving + 8)
    r0 = render(world, K, T[moving + 8], *SIZE)
    sharp_rgb, on = shade(r0, "clone", 0.0), busy.dynamic(r0) > 0
    assert on.sum() > 1000
    for w, T_s, sun in busy.exposure(T[moving + 8], moving + 8)[::2]:
        exact = shade(render(w, K, T_s, *SIZE), "clone", sun).astype(float)
        moved = layouts._sample_view(sharp_rgb, r0, K, T[moving + 8], world, w, T_s).astype(float)
        assert np.abs(moved - exact)[on].mean() < np.abs(sharp_rgb - exact)[on].mean() / 3
    stopped = int(np.flatnonzero(sharp.speed < 1e-9)[2])  # a full stop: nothing moves, nothing blurs
    assert np.array_equal(layouts._render(sharp, T[stopped], SIZE, stopped)[1],
                          layouts._render(blurred, T[stopped], SIZE, stopped)[1])
    with pytest.raises(InvalidValueError, match="shorter than a frame"):
        Effects(blur=0.1)


# ---- lateral motion
def test_lane_sway_moves_the_vehicle_across_its_lane_with_its_heading_and_not_while_stopped():
    flat, swayed = layouts.make_drive(12, 100), layouts.make_drive(12, 100, effects=Effects(sway=0.3))
    P, Q = flat.vehicle_to_world[:, :3, 3], swayed.vehicle_to_world[:, :3, 3]
    right = flat.vehicle_to_world[:, :3, 0]
    lateral = np.einsum("ij,ij->i", Q - P, right)
    assert np.abs(Q - P - lateral[:, None] * right).max() < 1e-9  # only across the path
    assert 0.1 < np.abs(lateral).max() <= 0.3 + 1e-12
    # the heading follows the wander: the forward axis turns by atan(dd/ds)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    moving = np.flatnonzero(np.diff(s) > 0.3)
    with np.errstate(divide="ignore", invalid="ignore"):  # the stop: no distance, no slope
        slope = np.gradient(lateral, s)[moving]
    fwd_f, fwd_s = flat.vehicle_to_world[moving, :3, 2], swayed.vehicle_to_world[moving, :3, 2]
    turned = np.arcsin(np.einsum("ij,ij->i", np.cross(fwd_f, fwd_s), flat.vehicle_to_world[moving, :3, 1]))
    assert np.abs(turned - np.arctan(slope)).max() < 2e-3
    stopped = np.flatnonzero(flat.speed == 0)
    assert np.array_equal(swayed.vehicle_to_world[stopped[0]], swayed.vehicle_to_world[stopped[-1]])
