"""Synthetic world + ray-cast renderer: determinism, exact depth, photometric warp
consistency, ORB texture density, route properties and render time."""

from __future__ import annotations

import dataclasses
import math
import time

import cv2
import numpy as np
import pytest

from orbsfm.synth import render as rn
from orbsfm.synth.city import make_world
from orbsfm.synth.rig import CAMERA_HEIGHT_M
from orbsfm.synth.routes import make_route
from orbsfm.synth.scene import Trajectory, World, camera_mount, camera_poses

K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.854], [0.0, 0.0, 1.0]])
W, H = 1242, 375


@pytest.fixture(scope="module")
def world0() -> World:
    return make_world(0)


@pytest.fixture(scope="module")
def route0(world0: World) -> Trajectory:
    return make_route(world0, 0, 200)


def _pose(x: float, z: float, yaw: float = 0.0, height: float = CAMERA_HEIGHT_M) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    t = np.eye(4)
    t[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    t[:3, 3] = (x, -height, z)
    return t


def _with_boxes(world: World, boxes: np.ndarray) -> World:
    n = len(boxes)
    return dataclasses.replace(
        world, boxes=np.asarray(boxes, np.float64).reshape(n, 6), kind=np.zeros(n, np.int8),
        side_tex=np.full(n, 1, np.int16), top_tex=np.full(n, 1, np.int16),
        tex_offset=np.zeros((n, 2)), tint=np.ones((n, 3), np.float32))


def warp_error(r0: rn.Render, r1: rn.Render, T0: np.ndarray, T1: np.ndarray,
               condition: str = "clone") -> tuple[float, float]:
    """Warp frame 1 into frame 0 with depth_0, the relative pose and K.

    Returns (mean absolute error on a 0..1 scale over valid pixels, valid fraction).
    Valid: frame-0 pixel not sky, lands inside frame 1 in front of the camera, and
    is not occluded there (|z_proj - depth_1| / z_proj < 2%).
    """
    i0 = rn.shade(r0, condition).astype(np.float32) / 255.0
    i1 = rn.shade(r1, condition).astype(np.float32) / 255.0
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    d = r0.depth.astype(np.float64)
    fin = np.isfinite(d)
    d = np.where(fin, d, 1.0)
    P = np.stack([(u - K[0, 2]) / K[0, 0] * d, (v - K[1, 2]) / K[1, 1] * d, d], axis=-1)
    rel = np.linalg.inv(T1) @ T0
    Q = P @ rel[:3, :3].T + rel[:3, 3]
    z = Q[..., 2]
    zs = np.where(z > 0.1, z, 1.0)
    pu = K[0, 0] * Q[..., 0] / zs + K[0, 2]
    pv = K[1, 1] * Q[..., 1] / zs + K[1, 2]
    ok = fin & (z > 0.1) & (pu >= 0) & (pu <= W - 1) & (pv >= 0) & (pv <= H - 1)
    mu = np.where(ok, pu, -10.0).astype(np.float32)
    mv = np.where(ok, pv, -10.0).astype(np.float32)
    warped = cv2.remap(i1, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    d1 = np.where(np.isfinite(r1.depth), r1.depth, np.float32(1e9))
    d1s = cv2.remap(d1, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    ok &= np.abs(d1s - zs) / zs < 0.02
    err = np.abs(warped - i0).mean(axis=-1)
    return float(err[ok].mean()), float(ok.mean())


# ----------------------------------------------------------------- determinism


def test_determinism(world0: World) -> None:
    tr = make_route(world0, 3, 20)
    T = camera_poses(tr)[5]
    a = rn.render(world0, K, T, W, H)
    b = rn.render(make_world(0), K, T, W, H)
    assert np.array_equal(a.albedo, b.albedo)
    assert np.array_equal(a.depth, b.depth)
    assert np.array_equal(a.normal_class, b.normal_class)
    tr2 = make_route(world0, 3, 20)
    assert np.array_equal(tr.position, tr2.position) and np.array_equal(tr.speed, tr2.speed)
    w1 = make_world(1)
    c = rn.render(w1, K, T, W, H)
    assert not np.array_equal(a.albedo, c.albedo)
    assert np.mean(np.abs(a.albedo - c.albedo)) > 0.02
    assert len(w1.boxes) != len(world0.boxes) or not np.array_equal(w1.boxes, world0.boxes)
    other = make_route(world0, 4, 20)
    assert np.abs(other.position[0] - tr.position[0]).max() > 1.0


# ------------------------------------------------------------------- depth


def test_ground_depth_exact(world0: World) -> None:
    empty = _with_boxes(world0, np.zeros((0, 6)))
    h = 1.65
    r = rn.render(empty, K, _pose(3.0, 7.0, 0.4, h), W, H)
    v = np.arange(H, dtype=np.float64)
    below = v > K[1, 2] + 1.0
    expect = h * K[1, 1] / (v[below] - K[1, 2])
    got = r.depth[below].astype(np.float64)  # (rows, W): level camera -> independent of u
    assert np.all(np.abs(got - expect[:, None]) / expect[:, None] < 1e-4)
    assert np.all(r.normal_class[below] == rn.GROUND)
    assert np.all(np.isinf(r.depth[v < K[1, 2] - 1.0]))
    assert np.all(r.normal_class[v < K[1, 2] - 1.0] == rn.SKY)


def test_box_face_depth_exact(world0: World) -> None:
    # a wall ahead (-z face at z = 20) and a long wall on the left whose +x face
    # runs past the camera (crosses the near plane: exercised clipping)
    boxes = np.array([[-30.0, -12.0, 20.0, 30.0, 0.0, 25.0],
                      [-9.0, -8.0, -10.0, -3.0, 0.0, 19.0]])
    w = _with_boxes(world0, boxes)
    yaw = math.radians(-20.0)
    T = _pose(0.0, 0.0, yaw)
    r = rn.render(w, K, T, W, H)
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1) @ T[:3, :3].T
    c = T[:3, 3]
    t_front = (20.0 - c[2]) / rays[..., 2]
    t_left = (-3.0 - c[0]) / rays[..., 0]
    m_front = r.normal_class == rn.NEG_Z
    m_left = r.normal_class == rn.POS_X
    assert m_front.sum() > 20000 and m_left.sum() > 20000
    assert np.max(np.abs(r.depth[m_front] - t_front[m_front]) / t_front[m_front]) < 1e-4
    assert np.max(np.abs(r.depth[m_left] - t_left[m_left]) / t_left[m_left]) < 1e-4
    # every pixel whose analytic ray hits the left wall first (away from its edges) shows it
    p = c + t_left[..., None] * rays
    hit = (t_left > 0.1) & (p[..., 1] > -7.9) & (p[..., 1] < -0.1) & (p[..., 2] > -9.9) & (p[..., 2] < 18.9)
    hit &= t_left < np.where(t_front > 0, t_front, np.inf)
    assert hit.sum() > 20000
    assert np.mean(m_left[hit]) > 0.999


# -------------------------------------------------------------------- warp


def test_warp_straight_and_turn(world0: World, route0: Trajectory) -> None:
    poses = camera_poses(route0, camera_mount(CAMERA_HEIGHT_M))
    moving = np.flatnonzero((route0.speed[:-1] > 3.0) & (np.abs(route0.yaw_rate[:-1]) < 1e-6))
    turning = np.flatnonzero(np.abs(route0.yaw_rate[:-1]) > 0.3)
    assert len(moving) and len(turning)
    for k in (int(moving[len(moving) // 2]), int(turning[len(turning) // 2])):
        r0 = rn.render(world0, K, poses[k], W, H)
        r1 = rn.render(world0, K, poses[k + 1], W, H)
        step = np.linalg.norm(route0.position[k + 1] - route0.position[k])
        mae, valid = warp_error(r0, r1, poses[k], poses[k + 1])
        dyaw = math.degrees(route0.yaw[k + 1] - route0.yaw[k])
        print(f"warp frame {k}: step {step:.2f} m, dyaw {dyaw:.2f} deg, MAE {mae:.4f}, valid {valid:.2f}")
        assert step > 0.2
        assert valid > 0.5
        assert mae < 0.02


# --------------------------------------------------------------------- ORB


def test_orb_keypoints(world0: World, route0: Trajectory) -> None:
    poses = camera_poses(route0)
    orb = cv2.ORB_create(nfeatures=1000, scaleFactor=2)
    for k in (0, 90, 170):
        gray = cv2.cvtColor(rn.shade(rn.render(world0, K, poses[k], W, H)), cv2.COLOR_RGB2GRAY)
        n_full = len(orb.detect(gray, None))
        n_small = len(orb.detect(cv2.resize(gray, (832, 256), interpolation=cv2.INTER_AREA), None))
        print(f"ORB frame {k}: {n_full} at 1242x375, {n_small} at 832x256")
        # with scaleFactor 2 ORB's pyramid caps the count at 878 (1242x375), 779 (832x256)
        assert n_full >= 840
        assert n_small >= 700


# ------------------------------------------------------------------- route


def _longest_run(mask: np.ndarray) -> int:
    best = cur = 0
    for m in mask:
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best


def test_route_properties(world0: World, route0: Trajectory) -> None:
    tr, fps = route0, 10.0
    n = len(tr.times)
    assert n == 200 and np.allclose(np.diff(tr.times), 1 / fps)
    assert tr.position.shape == (n, 2) and tr.yaw.shape == tr.speed.shape == tr.yaw_rate.shape == (n,)
    assert (tr.yaw_rate > 0.2).any(), "no right turn"
    assert (tr.yaw_rate < -0.2).any(), "no left turn"
    assert _longest_run(tr.speed == 0.0) >= fps, "no full stop of >= 1 s"
    assert tr.speed.min() >= 0.0 and tr.speed.max() <= 12.5
    # speeds consistent with the positions, yaw rates with the yaw
    step = np.linalg.norm(np.diff(tr.position, axis=0), axis=1) * fps
    assert np.max(np.abs(step - 0.5 * (tr.speed[1:] + tr.speed[:-1]))) < 0.05
    dyaw = np.diff(np.unwrap(tr.yaw)) * fps
    assert np.max(np.abs(dyaw - 0.5 * (tr.yaw_rate[1:] + tr.yaw_rate[:-1]))) < 0.1
    # heading convention: motion along (sin yaw, cos yaw)
    mv = step > 1.0
    head = np.stack([np.sin(tr.yaw[:-1]), np.cos(tr.yaw[:-1])], 1)
    dp = np.diff(tr.position, axis=0)
    dirs = dp / np.linalg.norm(dp, axis=1, keepdims=True).clip(1e-9)
    assert np.min(np.sum(head[mv] * dirs[mv], axis=1)) > 0.95
    T = tr.vehicle_to_world()
    assert np.allclose(T[:, :3, 2], np.stack([np.sin(tr.yaw), 0 * tr.yaw, np.cos(tr.yaw)], 1))
    assert np.allclose(T[:, :3, 0], np.stack([np.cos(tr.yaw), 0 * tr.yaw, -np.sin(tr.yaw)], 1))
    assert np.allclose(np.linalg.det(T[:, :3, :3]), 1.0)
    # never inside a box: camera centres and the vehicle's footprint
    cams = camera_poses(tr)[:, :3, 3]
    assert np.allclose(cams[:, 1], -CAMERA_HEIGHT_M)
    assert not world0.points_in_boxes(cams, margin=0.3).any()
    assert not world0.footprints_hit(tr.position, 1.0, 2.4, tr.yaw).any()
    # a long drive stays clear too
    long = make_route(world0, 7, 1500)
    assert not world0.footprints_hit(long.position, 1.0, 2.4, long.yaw).any()


def test_short_routes_move(world0: World) -> None:
    for seed in range(4):
        tr = make_route(world0, seed, 30)
        step = np.linalg.norm(np.diff(tr.position, axis=0), axis=1)
        assert np.mean(tr.speed >= 3.0) > 0.8
        assert step.min() > 0.25 and step.max() < 1.3
        assert (tr.speed > 0).all()  # short routes never stop


# -------------------------------------------------------------- conditions


def test_shade_conditions(world0: World, route0: Trajectory) -> None:
    r = rn.render(world0, K, camera_poses(route0)[10], W, H)
    imgs = {c: rn.shade(r, c) for c in rn.CONDITIONS}
    for c, im in imgs.items():
        assert im.shape == (H, W, 3) and im.dtype == np.uint8
    names = list(imgs)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            diff = np.abs(imgs[names[i]].astype(int) - imgs[names[j]].astype(int)).mean()
            assert diff > 3.0, (names[i], names[j])
    sky = r.normal_class == rn.SKY
    if sky.any():
        fog = np.asarray(rn.FOG_COLOUR) * 255
        assert np.abs(imgs["fog"][sky].astype(float) - fog).max() <= 1.0
    assert np.array_equal(rn.shade(r, "morning"), imgs["morning"])
    with pytest.raises(ValueError):
        rn.shade(r, "night")


# -------------------------------------------------------------------- time


def test_render_time(world0: World, route0: Trajectory) -> None:
    poses = camera_poses(route0)
    n_threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        rn.render(world0, K, poses[0], W, H)  # warm up
        times = []
        for k in (20, 100, 180):
            t0 = time.perf_counter()
            rn.render(world0, K, poses[k], W, H)
            times.append(time.perf_counter() - t0)
    finally:
        cv2.setNumThreads(n_threads)
    print(f"render time per frame {W}x{H}: mean {np.mean(times):.3f} s, max {np.max(times):.3f} s")
    assert np.max(times) < 1.5
