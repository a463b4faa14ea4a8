"""The synthetic world's data types: the street grid, its textured boxes, a vehicle trajectory.

Conventions (shared with :mod:`orbsfm.synth.render` and the dataset writers):

* World frame: x = east, y = DOWN (gravity), z = north. The ground is the plane
  y = 0; "height above ground" is -y. Metres.
* Street grid (Manhattan): north-south streets are centred on
  ``x = World.street_x(i)``, east-west streets on ``z = World.street_z(j)``. Each
  street is a road of half width ``road_half_width`` (curb to centre line) with a
  parking lane of :data:`PARKING_LANE_M` along each curb, then a sidewalk of
  ``sidewalk_width``; buildings stand inside the blocks beyond the sidewalks.
  Traffic keeps right: the driving lane centre is ``lane_offset`` to the right of
  the centre line.
* Yaw: ``yaw = 0`` faces +z (north); positive yaw turns towards +x (east), i.e.
  clockwise seen from above, so a positive yaw rate is a RIGHT turn. The heading
  vector in (x, z) is ``(sin yaw, cos yaw)``; the vehicle's right is
  ``(cos yaw, -sin yaw)``.
* Vehicle frame: x right, y down, z forward (camera-like), origin on the ground
  below the vehicle's reference point. ``Trajectory.vehicle_to_world`` gives
  ``T_wv = [[R_y(yaw), (x, 0, z)], [0, 1]]`` with
  ``R_y(yaw) = [[cos, 0, sin], [0, 1, 0], [-sin, 0, cos]]``. A camera mounted at
  height h is ``T_wc = T_wv @ camera_mount(h)`` (see :func:`camera_poses`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orbsfm.synth.rig import CAMERA_HEIGHT_M  # one camera height: the rig's
from orbsfm.synth.terrain import Terrain


KIND_BUILDING = 0
KIND_CAR = 1
KIND_VAN = 2
KIND_POLE = 3
KIND_BIN = 4

GROUND_TEXEL_M = 1.0 / 32.0
FACADE_TEXEL_M = 1.0 / 40.0
PARKING_LANE_M = 2.2
"""Width of the parking lane along each curb (the solid edge line is its inner border)."""
CROSSWALK_M = (0.6, 3.6)
"""Zebra crossing, as distances beyond the intersection edge."""
STOP_LINE_M = (4.0, 4.4)
"""Stop line, as distances beyond the intersection edge."""
STOP_SETBACK_M = 6.2
"""A stopping vehicle's reference point halts this far before the intersection edge."""
PARKING_CLEAR_M = 8.0
"""No parked car within this distance of an intersection edge."""



# --------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Texture:
    """A tiling RGB texture with its mip chain.

    levels: level l is ``(h0 / 2**l, w0 / 2**l, 3)`` uint8 RGB (level 0 finest),
    made by wrap-padded ``cv2.pyrDown``; texel ``(i, j)`` of level l is centred at
    level-0 texel ``(i * 2**l, j * 2**l)``. texel_m: metres per level-0 texel.
    """

    levels: tuple[np.ndarray, ...]
    texel_m: float

    @property
    def shape(self) -> tuple[int, int]:
        """Level-0 (rows, cols)."""
        h, w = self.levels[0].shape[:2]
        return int(h), int(w)


@dataclass
class World:
    """Boxes on a ground plane, their textures and the street grid.

    boxes: (M, 6) float64 ``[xmin, ymin, zmin, xmax, ymax, zmax]`` (ymax = 0 on the
    ground, ymin = -height). kind: (M,) int8 ``KIND_*``. side_tex / top_tex: (M,)
    int16 indices into ``textures`` for the vertical faces / the top face.
    tex_offset: (M, 2) float64 metres added to world x (faces normal to z, top) and
    world z (faces normal to x, top) before the texture lookup. tint: (M, 3)
    float32 multiplies the looked-up albedo. clouds: (h, w) float32 in [0, 1],
    cloud density over (elevation 0..90 deg down the rows, azimuth -180..180 deg
    across the columns). terrain: the ground's height field, or None for the plane
    y = 0; ``boxes`` are then given on a flat ground and :meth:`seated_boxes` stands
    them on it.
    """

    seed: int
    extent_m: float
    period_x: float
    period_z: float
    origin_x: float
    origin_z: float
    road_half_width: float
    sidewalk_width: float
    lane_offset: float
    street_i: tuple[int, int]
    street_j: tuple[int, int]
    boxes: np.ndarray
    kind: np.ndarray
    side_tex: np.ndarray
    top_tex: np.ndarray
    tex_offset: np.ndarray
    tint: np.ndarray
    textures: tuple[Texture, ...]
    ground_tex: int
    clouds: np.ndarray
    terrain: Terrain | None = None  # grades (orbsfm.synth.terrain); None: the flat plane y = 0

    def seated_boxes(self) -> np.ndarray:
        """(M, 6) the boxes where they stand: on the terrain, or ``boxes`` on a flat ground."""
        return self.boxes if self.terrain is None else self.terrain.seat(self.boxes)

    def street_x(self, i: int) -> float:
        """x of the centre line of north-south street i."""
        return self.origin_x + i * self.period_x

    def street_z(self, j: int) -> float:
        """z of the centre line of east-west street j."""
        return self.origin_z + j * self.period_z

    def points_in_boxes(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """points: (N, 3) world -> (N,) bool, inside any box grown by ``margin``."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        b = self.boxes
        out = np.zeros(len(p), dtype=bool)
        for k in range(0, len(p), 256):
            q = p[k : k + 256, None, :]
            inside = np.all((q >= b[None, :, :3] - margin) & (q <= b[None, :, 3:] + margin), axis=2)
            out[k : k + 256] = inside.any(axis=1)
        return out

    def footprints_hit(self, xz: np.ndarray, half_width: float, half_length: float,
                       yaw: np.ndarray) -> np.ndarray:
        """Vehicle rectangles (centre xz: (N, 2), yaw: (N,)) -> (N,) bool, overlapping any box.

        Samples 9 points of each rectangle (corners, edge midpoints, centre) at
        0.5 m above the ground; boxes are never thinner than the sample spacing.
        """
        xz = np.asarray(xz, dtype=np.float64).reshape(-1, 2)
        yaw = np.asarray(yaw, dtype=np.float64).reshape(-1)
        fwd = np.stack([np.sin(yaw), np.cos(yaw)], axis=1)
        right = np.stack([np.cos(yaw), -np.sin(yaw)], axis=1)
        hits = np.zeros(len(xz), dtype=bool)
        for a in (-1.0, 0.0, 1.0):
            for b in (-1.0, 0.0, 1.0):
                q = xz + a * half_length * fwd + b * half_width * right
                pts = np.stack([q[:, 0], np.full(len(q), -0.5), q[:, 1]], axis=1)
                hits |= self.points_in_boxes(pts)
        return hits


@dataclass(frozen=True)
class Trajectory:
    """A vehicle route sampled at uniform times.

    times: (N,) float64 seconds from 0 at 1/fps. position: (N, 2) float64 ground
    position (x, z). yaw: (N,) float64 radians in (-pi, pi]; 0 faces +z (north),
    positive towards +x (east) = clockwise from above (see module docstring).
    speed: (N,) float64 m/s >= 0 (exactly 0 while stopped). yaw_rate: (N,) float64
    rad/s, positive = turning right.
    """

    times: np.ndarray
    position: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    yaw_rate: np.ndarray

    def vehicle_to_world(self) -> np.ndarray:
        """(N, 4, 4) float64 T_wv: vehicle frame (x right, y down, z forward, origin on
        the ground) to world, ``R = R_y(yaw) = [[c, 0, s], [0, 1, 0], [-s, 0, c]]``."""
        n = len(self.times)
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        t = np.zeros((n, 4, 4), dtype=np.float64)
        t[:, 0, 0], t[:, 0, 2] = c, s
        t[:, 1, 1] = 1.0
        t[:, 2, 0], t[:, 2, 2] = -s, c
        t[:, 0, 3] = self.position[:, 0]
        t[:, 2, 3] = self.position[:, 1]
        t[:, 3, 3] = 1.0
        return t


def camera_mount(height_m: float = CAMERA_HEIGHT_M, right_m: float = 0.0,
                 forward_m: float = 0.0) -> np.ndarray:
    """(4, 4) T_vc: a camera with the vehicle's axes, ``height_m`` above the ground,
    ``right_m`` to the right and ``forward_m`` ahead of the reference point."""
    t = np.eye(4)
    t[:3, 3] = (right_m, -height_m, forward_m)
    return t


def camera_poses(traj: Trajectory, mount: np.ndarray | None = None) -> np.ndarray:
    """(N, 4, 4) camera-to-world poses ``T_wv @ mount`` (default :func:`camera_mount`)."""
    m = camera_mount() if mount is None else np.asarray(mount, dtype=np.float64)
    return traj.vehicle_to_world() @ m
