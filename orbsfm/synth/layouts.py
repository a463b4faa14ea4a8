"""Write rendered sequences in the three native download layouts.

- KITTI-raw: ``{date}/calib_*.txt`` and ``{date}/{date}_drive_NNNN_sync/``
  with ``image_02``/``image_03`` PNGs, OXTS packets and timestamps, plus
  ``proj_depth/groundtruth/image_0X`` (uint16, metres x 256, 0 = none) as in
  KITTI's depth annotations.
- KITTI odometry: ``sequences/NN/{image_2, calib.txt, times.txt}``,
  ``poses/NN.txt``, plus ``sequences/NN/depth_2`` (synthetic only, same
  encoding as proj_depth).
- Virtual KITTI 2: ``SceneNN/{condition}/frames/{rgb,depth}/Camera_0``,
  ``intrinsic.txt``, ``extrinsic.txt``.

With traffic (``synthetic.effects.traffic``) each layout also holds a per-frame
dynamic mask, uint8 PNG, 255 where a moving vehicle is the nearest surface
(synthetic only, beside the depth: ``{drive}/dynamic/image_0X/``,
``sequences/NN/dynamic_2/``, ``{condition}/frames/dynamic/Camera_0/dynamic_NNNNN.png``).

Every folder is written to a temporary sibling and renamed when complete.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from orbsfm.io.atomic import atomic_directory, write_text
from orbsfm.synth import rig
from orbsfm.synth.effects import (Effects, apply_photometric, body_motion, body_transforms, exposure_gains,
                                  exposure_offsets, lane_sway, plain_walls)
from orbsfm.synth.terrain import climbing_terrain, grade_motion, make_terrain
from orbsfm.synth.traffic import Traffic, dynamic_mask, make_traffic

FPS = 10.0
START_TIME = dt.datetime(2011, 9, 26, 13, 2, 25, tzinfo=dt.timezone.utc)
LAT0, LON0, ALT0 = 49.011, 8.4165, 112.0  # Karlsruhe, as KITTI
EARTH_RADIUS = 6378137.0
OXTS_FORMAT = """lat:   latitude of the oxts-unit (deg)
lon:   longitude of the oxts-unit (deg)
alt:   altitude of the oxts-unit (m)
roll:  roll angle (rad),    0 = level, positive = left side up,      range: -pi   .. +pi
pitch: pitch angle (rad),   0 = level, positive = front down,        range: -pi/2 .. +pi/2
yaw:   heading (rad),       0 = east,  positive = counter clockwise, range: -pi   .. +pi
vn:    velocity towards north (m/s)
ve:    velocity towards east (m/s)
vf:    forward velocity, i.e. parallel to earth-surface (m/s)
vl:    leftward velocity, i.e. parallel to earth-surface (m/s)
vu:    upward velocity, i.e. perpendicular to earth-surface (m/s)
ax:    acceleration in x, i.e. in direction of vehicle front (m/s^2)
ay:    acceleration in y, i.e. in direction of vehicle left (m/s^2)
az:    acceleration in z, i.e. in direction of vehicle top (m/s^2)
af:    forward acceleration (m/s^2)
al:    leftward acceleration (m/s^2)
au:    upward acceleration (m/s^2)
wx:    angular rate around x (rad/s)
wy:    angular rate around y (rad/s)
wz:    angular rate around z (rad/s)
wf:    angular rate around forward axis (rad/s)
wl:    angular rate around leftward axis (rad/s)
wu:    angular rate around upward axis (rad/s)
pos_accuracy:  position accuracy (north/east in m)
vel_accuracy:  velocity accuracy (north/east in m/s)
navstat:       navigation status
numsats:       number of satellites tracked by primary GPS receiver
posmode:       position mode of primary GPS receiver
velmode:       velocity mode of primary GPS receiver
orimode:       orientation mode of primary GPS receiver
"""

# vehicle frame (x right, y down, z forward) <- IMU frame (x forward, y left, z up)
R_VEHICLE_IMU = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])

Progress = Callable[[int], None]


def _noop(_: int) -> None:
    pass


@dataclass
class Drive:
    """A route through a world: what every layout writer renders from.

    ``vehicle_to_world`` includes the body's pitch, roll and heave when ``effects`` has a
    suspension; ``gains`` is the camera gain per frame (:mod:`orbsfm.synth.effects`)."""

    world: object
    vehicle_to_world: np.ndarray  # (N, 4, 4)
    speed: np.ndarray  # (N,) m/s
    times: np.ndarray  # (N,) s
    seed: int = 0
    effects: Effects = field(default_factory=Effects)
    gains: np.ndarray | None = None  # (N,); None: all ones
    traffic: Traffic | None = None

    def world_at(self, frame: int):
        """The world as frame ``frame`` sees it (the movers where they are then)."""
        return self.world if self.traffic is None else self.traffic.world_at(self.world, float(self.times[frame]))

    def sun_shift(self, frame: int) -> float:
        """Degrees the sun's azimuth has turned by ``frame`` (``effects.sun_drift``)."""
        return self.effects.sun_drift * float(self.times[frame])

    def dynamic(self, r) -> np.ndarray | None:
        """(H, W) uint8 dynamic mask of a render (255 on movers), None without traffic."""
        return None if self.traffic is None else dynamic_mask(r.box, self.traffic).astype(np.uint8) * 255

    def vehicle_at(self, t: float) -> np.ndarray:
        """(4, 4) vehicle-to-world at time ``t`` (s), between two frames: the translation
        linear, the rotation along the geodesic; held at the route's ends."""
        import cv2  # Rodrigues: the rotation's axis-angle and back

        times, T = self.times, self.vehicle_to_world
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
        a = float(np.clip((t - times[i]) / max(times[i + 1] - times[i], 1e-12), 0.0, 1.0))
        out = np.eye(4)
        axis_angle = cv2.Rodrigues(T[i, :3, :3].T @ T[i + 1, :3, :3])[0]
        out[:3, :3] = T[i, :3, :3] @ cv2.Rodrigues(a * axis_angle)[0]
        out[:3, 3] = (1 - a) * T[i, :3, 3] + a * T[i + 1, :3, 3]
        return out

    def exposure(self, T_wc: np.ndarray, frame: int) -> list[tuple[object, np.ndarray, float]]:
        """(world, camera-to-world, sun shift) of each render averaged into ``frame``'s image,
        the camera ``T_wc`` at the frame's time: the frame alone without ``effects.blur``; else
        one per sample of :func:`~orbsfm.synth.effects.exposure_offsets`, the camera carried along
        the route and the movers driven on."""
        out = []
        for dt in exposure_offsets(self.effects):
            if dt == 0:
                out.append((self.world_at(frame), T_wc, self.sun_shift(frame)))
                continue
            t = float(self.times[frame]) + float(dt)
            move = self.vehicle_at(t) @ np.linalg.inv(self.vehicle_to_world[frame])
            world = self.world if self.traffic is None else self.traffic.world_at(self.world, t)
            out.append((world, move @ T_wc, self.effects.sun_drift * t))
        return out

    def camera_view(self, rgb: np.ndarray, frame: int, camera: int = 0) -> np.ndarray:
        """The camera's image of a clean render of ``frame`` (gain and sensor noise applied)."""
        gain = 1.0 if self.gains is None else float(self.gains[frame])
        return apply_photometric(rgb, self.effects, self.seed, frame, gain, camera)


def make_drive(seed: int, frames: int, *, stops: bool = True, effects: Effects | None = None,
               climb: bool = False) -> Drive:
    """The world of ``seed`` and a route through it; ``climb`` (with ``effects.grade``) lays the
    route on a bump-and-grade ground that starts level and climbs (:func:`climbing_terrain`)."""
    from orbsfm.synth.city import make_world
    from orbsfm.synth.routes import make_route

    effects = effects or Effects()
    world = plain_walls(make_world(seed), effects, seed)
    traj = lane_sway(effects, seed, make_route(world, seed, frames, fps=FPS, stops=stops))
    T_wv = traj.vehicle_to_world()
    if effects.grade > 0:  # the vehicle rides the terrain: its height, pitch and roll
        terrain = (climbing_terrain(seed, effects.grade, np.asarray(traj.position)[0], float(traj.yaw[0])) if climb
                   else make_terrain(seed, effects.grade))
        world = replace(world, terrain=terrain)
        T_wv = T_wv @ body_transforms(grade_motion(world.terrain, np.asarray(traj.position), np.asarray(traj.yaw)))
    if effects.moves_body:
        T_wv = T_wv @ body_transforms(body_motion(effects, seed, np.asarray(traj.position)))
    traffic = None
    if effects.traffic > 0:
        world, traffic = make_traffic(world, traj, seed, effects.traffic)
    return Drive(world, T_wv, np.asarray(traj.speed), np.asarray(traj.times), seed=int(seed), effects=effects,
                 gains=exposure_gains(effects, seed, frames) if effects.exposure > 0 else None, traffic=traffic)


def _frame_render(drive: Drive, K: np.ndarray, T_wc: np.ndarray, size: tuple[int, int], frame: int):
    """The frame's render (its depth and dynamic mask) and what :func:`_shade_exposure` needs."""
    from orbsfm.synth.render import render

    world = drive.world_at(frame)
    return render(world, K, T_wc, size[0], size[1]), (drive, K, T_wc, frame, world)


def _shade_exposure(r, how: tuple, condition: str) -> np.ndarray:
    """(H, W, 3) uint8: the lit render, motion-blurred over the exposure with ``effects.blur``."""
    from orbsfm.synth.render import shade

    drive, K, T_wc, frame, world = how
    rgb = shade(r, condition, drive.sun_shift(frame))
    if drive.effects.blur <= 0:
        return rgb
    return _motion_blur(rgb, r, K, T_wc, world, drive.exposure(T_wc, frame))


def _motion_blur(rgb: np.ndarray, r, K: np.ndarray, T_wc: np.ndarray, world, samples: list) -> np.ndarray:
    """(H, W, 3) uint8: the mean over the exposure's ``samples`` ((world, camera-to-world, sun) of
    :meth:`Drive.exposure`) of :func:`_sample_view`, the frame's own time taken as it is."""
    acc = np.zeros(rgb.shape, np.float32)
    points = _frame_points(r, K, T_wc)
    for w, T, _sun in samples:
        acc += rgb if T is T_wc else _sample_view(rgb, r, K, T_wc, world, w, T, points).astype(np.float32)
    return np.clip(np.rint(acc / np.float32(len(samples))), 0, 255).astype(np.uint8)


def _frame_points(r, K: np.ndarray, T_wc: np.ndarray) -> tuple[np.ndarray, ...]:
    """Pixel grids u, v (H, W), world rays (H, W, 3) at camera z = 1, the sky (H, W) and each
    pixel's world point (H, W, 3; the sky's unused) of render ``r`` from camera ``T_wc``."""
    H, W = r.depth.shape
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1) @ T_wc[:3, :3].T
    sky = ~np.isfinite(r.depth)
    return u, v, rays, sky, T_wc[:3, 3] + rays * np.where(sky, 0.0, r.depth.astype(np.float64))[..., None]


def _sample_view(rgb: np.ndarray, r, K: np.ndarray, T_wc: np.ndarray, world, w, T: np.ndarray,
                 points: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """(H, W, 3) uint8: the frame's image ``rgb`` (render ``r``, camera ``T_wc``, ``world``) as the
    camera ``T`` sees it at another time of the exposure, when the world is ``w``.

    A velocity-buffer blur's sample, written by hand (no library moves an image along a known
    3-D motion): the point each pixel shows is placed in the world from the frame's depth,
    moved with the box it lies on (a vehicle that drives; ground, walls and sky stay), and
    projected into ``T``; the sky is a direction, so only the camera's rotation moves it. The
    image is then gathered from ``rgb`` against that motion (exact to first order: the motion
    in an exposure is a few pixels at most). One render and a remap a sample, where rendering
    each sample costs a render (and the light stays the frame's). ``points``:
    :func:`_frame_points` of the frame, when already made.
    """
    import cv2

    u, v, rays, sky, P = points or _frame_points(r, K, T_wc)
    if w is not world and r.box is not None:  # vehicles that drive carry their pixels along
        P = P.copy()
        start, moved = world.seated_boxes(), w.seated_boxes()
        shift = 0.5 * ((moved[:, :3] + moved[:, 3:]) - (start[:, :3] + start[:, 3:]))
        on = r.box >= 0
        P[on] += shift[r.box[on]]
    cam = np.where(sky[..., None], rays, P - T[:3, 3]) @ T[:3, :3]  # in the camera at the sample's time
    zc = np.maximum(cam[..., 2], 1e-6)
    # the point at pixel p is at p + f at the sample's time, so its image at p is the frame's at p - f
    mx = (2 * u - (K[0, 0] * cam[..., 0] / zc + K[0, 2])).astype(np.float32)
    my = (2 * v - (K[1, 1] * cam[..., 1] / zc + K[1, 2])).astype(np.float32)
    return cv2.remap(rgb, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _render(drive: Drive, T_wc: np.ndarray, size: tuple[int, int], frame: int, camera: int = 0,
            condition: str = "clone"):
    r, how = _frame_render(drive, rig.intrinsics(size), T_wc, size, frame)
    return r, drive.camera_view(_shade_exposure(r, how, condition), frame, camera)


def _write_mask(path: Path, mask: np.ndarray | None) -> None:
    """A dynamic mask PNG (uint8, 255 on moving vehicles); nothing without traffic."""
    if mask is not None:
        import cv2

        if not cv2.imwrite(str(path), mask):
            raise OSError(f"{path}: could not write image")


def _write_png(path: Path, rgb: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f"{path}: could not write image")


def _write_depth_png(path: Path, depth: np.ndarray, scale: float, sky: int) -> None:
    import cv2

    d = np.where(np.isfinite(depth), np.round(depth * scale), sky)
    cv2.imwrite(str(path), np.clip(d, 0, 65535).astype(np.uint16))


def _fmt(values: Sequence[float]) -> str:
    return " ".join(f"{v:.6e}" for v in values)


def _timestamp_lines(times: np.ndarray) -> str:
    lines = []
    for t in times:
        whole = int(np.floor(t))
        nanos = int(round((t - whole) * 1e9))
        stamp = START_TIME + dt.timedelta(seconds=whole)
        lines.append(f"{stamp:%Y-%m-%d %H:%M:%S}.{nanos:09d}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------- KITTI-raw


def write_kitti_raw_calib(date_dir: Path, size: tuple[int, int] = rig.NATIVE_SIZE) -> None:
    """The three per-date calibration files, in KITTI's text format."""
    date_dir.mkdir(parents=True, exist_ok=True)
    lines = ["calib_time: 01-Jan-2026 00:00:00", "corner_dist: 9.950000e-02"]
    K = rig.intrinsics(size)
    for cam in range(4):
        c = f"{cam:02d}"
        lines += [
            f"S_{c}: {_fmt(size)}",
            f"K_{c}: {_fmt(K.ravel())}",
            f"D_{c}: {_fmt([0, 0, 0, 0, 0])}",
            f"R_{c}: {_fmt(np.eye(3).ravel())}",
            f"T_{c}: {_fmt([-rig.CAMERA_X_OFFSET[cam], 0, 0])}",
            f"S_rect_{c}: {_fmt(size)}",
            f"R_rect_{c}: {_fmt((rig.R_RECT_00 if cam == 0 else np.eye(3)).ravel())}",
            f"P_rect_{c}: {_fmt(rig.projection(size, cam).ravel())}",
        ]
    write_text(date_dir / "calib_cam_to_cam.txt", "\n".join(lines) + "\n")
    Tv = rig.T_CAM0UNRECT_VELO
    write_text(
        date_dir / "calib_velo_to_cam.txt",
        "calib_time: 01-Jan-2026 00:00:00\n"
        f"R: {_fmt(Tv[:3, :3].ravel())}\nT: {_fmt(Tv[:3, 3])}\n"
        "delta_f: 0.000000e+00 0.000000e+00\ndelta_c: 0.000000e+00 0.000000e+00\n")
    Ti = rig.T_VELO_IMU
    write_text(
        date_dir / "calib_imu_to_velo.txt",
        f"calib_time: 01-Jan-2026 00:00:00\nR: {_fmt(Ti[:3, :3].ravel())}\nT: {_fmt(Ti[:3, 3])}\n")


def _euler_zyx(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), as OXTS defines them."""
    yaw = np.arctan2(R[1, 0], R[0, 0])
    pitch = -np.arcsin(np.clip(R[2, 0], -1, 1))
    roll = np.arctan2(R[2, 1], R[2, 2])
    return float(roll), float(pitch), float(yaw)


def imu_poses_world(drive: Drive) -> np.ndarray:
    """(N, 4, 4) IMU-to-world in the renderer's world frame."""
    T_vi = rig.rigid(R_VEHICLE_IMU, np.array([0.0, -rig.imu_height(), 0.0]))
    return drive.vehicle_to_world @ T_vi


def oxts_packets(drive: Drive) -> np.ndarray:
    """(N, 30) OXTS packets whose pykitti poses are the drive's IMU poses.

    pykitti: t = (s lon pi r / 180, s r log(tan((90 + lat) pi / 360)), alt) with
    s = cos(lat of the first packet); R = Rz(yaw) Ry(pitch) Rx(roll). We invert
    that Mercator projection around (LAT0, LON0).
    """
    T = imu_poses_world(drive)
    M = rig.M_ENU_WORLD
    scale = np.cos(np.radians(LAT0))
    tx0 = scale * LON0 * np.pi * EARTH_RADIUS / 180.0
    ty0 = scale * EARTH_RADIUS * np.log(np.tan((90.0 + LAT0) * np.pi / 360.0))
    p_enu = (M @ (T[:, :3, 3] - T[0, :3, 3]).T).T
    lon = (tx0 + p_enu[:, 0]) * 180.0 / (scale * np.pi * EARTH_RADIUS)
    lat = np.degrees(2.0 * np.arctan(np.exp((ty0 + p_enu[:, 1]) / (scale * EARTH_RADIUS)))) - 90.0
    alt = ALT0 + rig.imu_height() + p_enu[:, 2]
    angles = np.array([_euler_zyx(M @ R) for R in T[:, :3, :3]])
    yaw = np.unwrap(angles[:, 2])
    dt_ = 1.0 / FPS
    speed = drive.speed
    yaw_rate = np.gradient(yaw, dt_) if len(yaw) > 1 else np.zeros_like(yaw)
    accel = np.gradient(speed, dt_) if len(speed) > 1 else np.zeros_like(speed)
    n = len(T)
    out = np.zeros((n, 30))
    out[:, 0], out[:, 1], out[:, 2] = lat, lon, alt
    out[:, 3:6] = angles
    out[:, 6] = speed * np.sin(yaw)  # vn
    out[:, 7] = speed * np.cos(yaw)  # ve
    out[:, 8] = speed  # vf
    out[:, 11] = out[:, 14] = accel  # ax, af
    out[:, 12] = out[:, 15] = speed * yaw_rate  # ay, al (centripetal)
    out[:, 13] = out[:, 16] = 9.81  # az, au include gravity
    out[:, 19] = out[:, 22] = yaw_rate  # wz, wu
    out[:, 23], out[:, 24] = 0.02, 0.01
    out[:, 25:30] = (4, 11, 6, 6, 6)
    return out


def _oxts_line(p: np.ndarray) -> str:
    head = " ".join(repr(float(v)) for v in p[:25])
    return head + " " + " ".join(str(int(v)) for v in p[25:]) + "\n"


def camera_poses_kitti_raw(drive: Drive, camera: int) -> np.ndarray:
    """(N, 4, 4) rectified camera N to world: T_w_imu @ inv(T_camN_imu)."""
    return imu_poses_world(drive) @ np.linalg.inv(rig.T_cam_imu(camera))


def write_kitti_raw_drive(drive_dir: Path, drive: Drive, size: tuple[int, int] = rig.NATIVE_SIZE,
                          cameras: Sequence[int] = (2, 3), progress: Progress = _noop) -> None:
    """One ``{date}_drive_NNNN_sync`` folder (written atomically)."""
    n = len(drive.times)
    stamps = _timestamp_lines(drive.times)
    with atomic_directory(drive_dir) as tmp:
        oxts_dir = tmp / "oxts" / "data"
        oxts_dir.mkdir(parents=True)
        for i, p in enumerate(oxts_packets(drive)):
            (oxts_dir / f"{i:010d}.txt").write_text(_oxts_line(p))
        (tmp / "oxts" / "timestamps.txt").write_text(stamps)
        (tmp / "oxts" / "dataformat.txt").write_text(OXTS_FORMAT)
        for cam in cameras:
            img_dir = tmp / f"image_{cam:02d}" / "data"
            depth_dir = tmp / "proj_depth" / "groundtruth" / f"image_{cam:02d}"
            img_dir.mkdir(parents=True)
            depth_dir.mkdir(parents=True)
            (tmp / f"image_{cam:02d}" / "timestamps.txt").write_text(stamps)
            mask_dir = tmp / "dynamic" / f"image_{cam:02d}"
            if drive.traffic is not None:
                mask_dir.mkdir(parents=True)
            for i, T in enumerate(camera_poses_kitti_raw(drive, cam)):
                r, rgb = _render(drive, T, size, i, cam)
                _write_png(img_dir / f"{i:010d}.png", rgb)
                _write_depth_png(depth_dir / f"{i:010d}.png", r.depth, 256.0, 0)
                _write_mask(mask_dir / f"{i:010d}.png", drive.dynamic(r))
                progress(1)


# --------------------------------------------------------------- KITTI odometry

def camera_poses_odometry(drive: Drive) -> np.ndarray:
    """(N, 4, 4) rectified cam0 to world (the camera the pose files describe)."""
    return drive.vehicle_to_world @ rig.rigid(np.eye(3), np.array([0.0, -rig.CAMERA_HEIGHT_M, 0.0]))


def write_kitti_odometry(root: Path, sequence: str, drive: Drive, size: tuple[int, int] = rig.NATIVE_SIZE,
                         camera: int = 2, progress: Progress = _noop) -> None:
    """``sequences/NN`` (atomically) and ``poses/NN.txt``."""
    T_w_cam0 = camera_poses_odometry(drive)
    rel = np.linalg.inv(T_w_cam0[0]) @ T_w_cam0  # the pose file's world = first cam0
    T_camN_cam0 = rig.rigid(np.eye(3), np.array([rig.CAMERA_X_OFFSET[camera], 0.0, 0.0]))
    with atomic_directory(root / "sequences" / sequence) as tmp:
        img_dir = tmp / f"image_{camera}"
        depth_dir = tmp / f"depth_{camera}"
        img_dir.mkdir(parents=True)
        depth_dir.mkdir()
        mask_dir = tmp / f"dynamic_{camera}"
        if drive.traffic is not None:
            mask_dir.mkdir()
        calib = [f"P{c}: " + " ".join(f"{v:.12e}" for v in rig.projection(size, c).ravel()) for c in range(4)]
        Tr = (np.eye(4) @ rig.T_CAM0UNRECT_VELO)[:3].ravel()
        calib.append("Tr: " + " ".join(f"{v:.12e}" for v in Tr))
        (tmp / "calib.txt").write_text("\n".join(calib) + "\n")
        (tmp / "times.txt").write_text("".join(f"{t:.6e}\n" for t in drive.times))
        for i, T in enumerate(T_w_cam0 @ np.linalg.inv(T_camN_cam0)):
            r, rgb = _render(drive, T, size, i, camera)
            _write_png(img_dir / f"{i:06d}.png", rgb)
            _write_depth_png(depth_dir / f"{i:06d}.png", r.depth, 256.0, 0)
            _write_mask(mask_dir / f"{i:06d}.png", drive.dynamic(r))
            progress(1)
    pose_dir = root / "poses"
    pose_dir.mkdir(parents=True, exist_ok=True)
    write_text(pose_dir / f"{sequence}.txt",
                       "".join(" ".join(f"{v:.9e}" for v in T[:3].ravel()) + "\n" for T in rel))


# ---------------------------------------------------------------- Virtual KITTI 2

def vkitti2_intrinsics(size: tuple[int, int]) -> np.ndarray:
    fx, fy, cx, cy = rig.VKITTI2_K
    sx, sy = size[0] / rig.NATIVE_SIZE[0], size[1] / rig.NATIVE_SIZE[1]
    return np.array([[fx * sx, 0, (cx + 0.5) * sx - 0.5], [0, fy * sy, (cy + 0.5) * sy - 0.5], [0, 0, 1.0]])


def write_vkitti2_scene(scene_dir: Path, drive: Drive, conditions: Sequence[str],
                        size: tuple[int, int] = rig.NATIVE_SIZE, progress: Progress = _noop) -> None:
    """``SceneNN/{condition}/...`` for every condition (geometry rendered once a frame)."""
    import cv2

    K = vkitti2_intrinsics(size)
    T_w_cam0 = camera_poses_odometry(drive)
    T_w_cam1 = T_w_cam0 @ rig.rigid(np.eye(3), np.array([rig.VKITTI2_BASELINE, 0.0, 0.0]))
    n = len(T_w_cam0)
    with atomic_directory(scene_dir) as tmp:
        dirs = {}
        for cond in conditions:
            c = tmp / cond
            (c / "frames" / "rgb" / "Camera_0").mkdir(parents=True)
            (c / "frames" / "depth" / "Camera_0").mkdir(parents=True)
            if drive.traffic is not None:
                (c / "frames" / "dynamic" / "Camera_0").mkdir(parents=True)
            intr = ["frame cameraID K[0,0] K[1,1] K[0,2] K[1,2]"]
            extr = ["frame cameraID r1,1 r1,2 r1,3 t1 r2,1 r2,2 r2,3 t2 r3,1 r3,2 r3,3 t3 0 0 0 1"]
            for i in range(n):
                for cam, T in ((0, T_w_cam0[i]), (1, T_w_cam1[i])):
                    intr.append(f"{i} {cam} {K[0, 0]:.4f} {K[1, 1]:.4f} {K[0, 2]:.4f} {K[1, 2]:.4f}")
                    extr.append(f"{i} {cam} " + " ".join(f"{v:.9g}" for v in np.linalg.inv(T).ravel()))
            (c / "intrinsic.txt").write_text("\n".join(intr) + "\n")
            (c / "extrinsic.txt").write_text("\n".join(extr) + "\n")
            dirs[cond] = c
        for i in range(n):
            r, how = _frame_render(drive, K, T_w_cam0[i], size, i)
            mask = drive.dynamic(r)
            for cond, c in dirs.items():
                rgb = drive.camera_view(_shade_exposure(r, how, cond), i)
                _write_mask(c / "frames" / "dynamic" / "Camera_0" / f"dynamic_{i:05d}.png", mask)
                cv2.imwrite(str(c / "frames" / "rgb" / "Camera_0" / f"rgb_{i:05d}.jpg"),
                            cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 95])
                _write_depth_png(c / "frames" / "depth" / "Camera_0" / f"depth_{i:05d}.png", r.depth, 100.0, 65535)
            progress(1)
