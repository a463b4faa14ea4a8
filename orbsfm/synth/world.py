"""Synthetic street-grid world: textured boxes, procedural textures, vehicle routes.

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

import math
from dataclasses import dataclass

import cv2
import numpy as np

from orbsfm.errors import InvalidValueError
from orbsfm.synth.rig import CAMERA_HEIGHT_M  # one camera height: the rig's

"""Height of the camera optical centre above the ground (KITTI: 1.65 m)."""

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

_STOREY_M = 3.2
_FACADE_TILE = (512, 960)  # texels (rows = 4 storeys, cols = 24 m)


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
    across the columns).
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


# ---------------------------------------------------------------- noise helpers


def _wrap_pad(img: np.ndarray, pad: int) -> np.ndarray:
    if pad <= min(img.shape[:2]):
        return cv2.copyMakeBorder(img, pad, pad, pad, pad, cv2.BORDER_WRAP)
    widths = ((pad, pad), (pad, pad)) + ((0, 0),) * (img.ndim - 2)
    return np.pad(img, widths, mode="wrap")


def _wrap_blur(img: np.ndarray, sigma: float) -> np.ndarray:
    """Periodic Gaussian blur."""
    pad = int(math.ceil(3.0 * sigma)) + 1
    p = cv2.GaussianBlur(_wrap_pad(img, pad), (0, 0), sigma)
    return np.ascontiguousarray(p[pad:-pad, pad:-pad])


def _upsample_wrap(g: np.ndarray, f: int) -> np.ndarray:
    """Periodic bicubic upsampling by an integer factor."""
    if f == 1:
        return g
    p = 2
    gp = _wrap_pad(g, p)
    up = cv2.resize(gp, (gp.shape[1] * f, gp.shape[0] * f), interpolation=cv2.INTER_CUBIC)
    return np.ascontiguousarray(up[p * f : p * f + g.shape[0] * f, p * f : p * f + g.shape[1] * f])


def _noise(rng: np.random.Generator, h: int, w: int, cell: float) -> np.ndarray:
    """(h, w) float32 periodic smooth noise, unit std, correlation length ~cell texels."""
    f = 1
    while f * 2 <= max(1.0, cell / 2.0) and h % (f * 2) == 0 and w % (f * 2) == 0 and f < 64:
        f *= 2
    g = rng.standard_normal((h // f, w // f)).astype(np.float32)
    sig = cell / f / 2.5
    if sig > 0.3:
        g = _wrap_blur(g, sig)
    g = (g - g.mean()) / (g.std() + 1e-8)
    return _upsample_wrap(g, f)


def _pyramid(img: np.ndarray, max_levels: int = 9) -> tuple[np.ndarray, ...]:
    """Mip chain by wrap-padded cv2.pyrDown while both sides stay even and >= 8."""
    levels = [np.ascontiguousarray(img)]
    while len(levels) < max_levels:
        top = levels[-1]
        h, w = top.shape[:2]
        if h % 2 or w % 2 or min(h, w) < 16:
            break
        d = cv2.pyrDown(_wrap_pad(top, 4))[2:-2, 2:-2]
        levels.append(np.ascontiguousarray(d))
    return tuple(levels)


def _to_texture(img: np.ndarray, texel_m: float) -> Texture:
    u8 = np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
    return Texture(levels=_pyramid(u8), texel_m=float(texel_m))


def _cell_values(rng: np.random.Generator, n: int = 256) -> np.ndarray:
    return rng.random((n, n)).astype(np.float32)


# ------------------------------------------------------------------- textures


def _ground_texture(rng: np.random.Generator, px: float, pz: float, road_half: float,
                    sidewalk: float) -> Texture:
    """One grid period of ground, tile origin at an intersection centre.

    Rows follow z, columns follow x: texel (r, c) is at ``(x, z) = (c, r) * texel``
    relative to the intersection of street i = 0 and street j = 0. Built as one
    luminance channel plus a material map, coloured at the end.
    """
    t = GROUND_TEXEL_M
    nx, nz = int(round(px / t)), int(round(pz / t))
    xa = np.arange(nx, dtype=np.float32) * t
    za = np.arange(nz, dtype=np.float32) * t
    sx = np.where(xa < px / 2, xa, xa - px).astype(np.float32)  # signed offset from N-S centre
    sz = np.where(za < pz / 2, za, za - pz).astype(np.float32)
    ax, az = np.abs(sx), np.abs(sz)
    R = np.float32(road_half)
    road_ns, road_ew = ax <= R, az <= R
    road = road_ns[None, :] | road_ew[:, None]
    beyond = np.minimum(ax[None, :], az[:, None]) - R  # distance past the nearer curb line
    M_ASPH, M_WALK, M_INNER, M_PAINT = 0, 1, 2, 3
    tints = np.array([[0.98, 1.0, 1.04], [1.0, 0.98, 0.95], [1.0, 0.95, 0.8], [1.0, 1.0, 0.97]], np.float32)

    # asphalt: low + mid frequency noise, gravel grain and speckle
    lum = 0.30 + 0.03 * _noise(rng, nz, nx, 160) + 0.035 * _noise(rng, nz, nx, 10)
    grain = rng.random((nz, nx), dtype=np.float32)  # uniform: cheaper, Gaussian after the blur
    lum += 0.38 * (cv2.GaussianBlur(_wrap_pad(grain, 3), (0, 0), 0.8)[3:-3, 3:-3] - 0.5)
    np.add(lum, 0.16, out=lum, where=grain > 0.985)
    np.subtract(lum, 0.10, out=lum, where=grain < 0.01)
    del grain
    # stains: thresholded mid-frequency noise gives irregular blobs with crisp edges
    st = _noise(rng, nz, nx, 28)
    np.subtract(lum, 0.07, out=lum, where=st > 1.1)
    np.subtract(lum, 0.04, out=lum, where=st < -1.4)
    del st
    # sealed cracks: dark random-walk polylines, drawn with wrapped copies (seamless)
    cr = np.zeros((nz, nx), np.uint8)
    for _ in range(int(px * pz / 30)):
        n_seg = int(rng.integers(4, 14))
        steps = rng.uniform(0.15, 0.6, n_seg)
        angs = rng.uniform(0, 2 * np.pi) + np.cumsum(rng.normal(0.0, 0.6, n_seg))
        pts = np.cumsum(np.stack([np.cos(angs) * steps, np.sin(angs) * steps], 1), axis=0)
        pts = pts + rng.uniform(0, 1, 2) * (px, pz)
        th = int(rng.integers(1, 3))
        for ox_ in (-px, 0.0, px):
            for oz_ in (-pz, 0.0, pz):
                q = ((pts + (ox_, oz_)) / t).round().astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(cr, [q], False, 255, th, lineType=cv2.LINE_8)
    np.multiply(lum, 0.55, out=lum, where=cr > 0)
    del cr
    for _ in range(int(rng.integers(5, 10))):  # repair patches (darker rectangles)
        w_, h_ = rng.uniform(0.8, 3.0), rng.uniform(0.8, 4.0)
        if rng.random() < 0.5:
            cx, cz = rng.uniform(-road_half + 1, road_half - 1), rng.uniform(road_half + 6, pz / 2 - 2)
            cz *= rng.choice([-1.0, 1.0])
        else:
            cz, cx = rng.uniform(-road_half + 1, road_half - 1), rng.uniform(road_half + 6, px / 2 - 2)
            cx *= rng.choice([-1.0, 1.0])
        c0, c1 = int(((cx - w_ / 2) % px) / t), int(((cx + w_ / 2) % px) / t)
        r0, r1 = int(((cz - h_ / 2) % pz) / t), int(((cz + h_ / 2) % pz) / t)
        if c1 > c0 and r1 > r0:
            lum[r0:r1, c0:c1] = lum[r0:r1, c0:c1] * 0.8 + 0.02

    # sidewalk slabs (0.75 m) with dark joints, curb band, gutter line; block interior
    mat = np.zeros((nz, nx), np.uint8)
    side_mask = (~road) & (beyond <= sidewalk)
    mat[side_mask] = M_WALK
    mat[(~road) & ~side_mask] = M_INNER
    slab = 0.75
    ix = np.floor(sx / slab).astype(np.int64) % 256
    iz = np.floor(sz / slab).astype(np.int64) % 256
    vals = _cell_values(rng)[iz[:, None], ix[None, :]]
    walk = 0.55 + 0.10 * (vals - 0.5) + 0.025 * _noise(rng, nz, nx, 6)
    joint = ((sx % slab) < t)[None, :] | ((sz % slab) < t)[:, None]
    np.multiply(walk, 0.55, out=walk, where=joint)
    np.copyto(walk, 0.66 + 0.03 * (vals - 0.5), where=(~road) & (beyond <= 0.22))  # curb stones
    np.copyto(walk, np.float32(0.18), where=(~road) & (beyond <= 0.03))  # gutter shadow line
    np.copyto(lum, walk, where=side_mask)
    del walk, vals, joint, side_mask
    np.copyto(lum, 0.24 + 0.05 * _noise(rng, nz, nx, 8), where=mat == M_INNER)

    # paint
    paint = np.zeros((nz, nx), dtype=bool)
    lane = R - PARKING_LANE_M
    for lateral_is_x in (True, False):
        # street along z (lateral x) or along x (lateral z); a = lateral, b = along
        sa, aa, sb, ab, pb = (sx, ax, sz, az, pz) if lateral_is_x else (sz, az, sx, ax, px)

        def outer(ma: np.ndarray, mb: np.ndarray) -> np.ndarray:
            return (mb[:, None] & ma[None, :]) if lateral_is_x else (ma[:, None] & mb[None, :])

        dash = ((pb / 2 - ab) % 6.0) < 3.0
        paint |= outer(aa <= 0.075, dash & (ab > R + 5.0))  # dashed centre line
        paint |= outer(np.abs(aa - lane) <= 0.06, ab > R + STOP_LINE_M[1] + 0.2)  # solid edge lines
        zebra = (ab >= R + CROSSWALK_M[0]) & (ab <= R + CROSSWALK_M[1])
        paint |= outer((aa <= R - 0.3) & ((sa % 1.0) < 0.5), zebra)
        # stop lines across the right-hand lane of traffic approaching the intersection:
        # northbound (+z) keeps to +x and approaches from -z; eastbound (+x) keeps to -z
        # and approaches from -x; southbound / westbound mirror these.
        sgn = 1.0 if lateral_is_x else -1.0
        near_side = (sb <= -(R + STOP_LINE_M[0])) & (sb >= -(R + STOP_LINE_M[1]))
        far_side = (sb >= R + STOP_LINE_M[0]) & (sb <= R + STOP_LINE_M[1])
        paint |= outer((sgn * sa >= 0.15) & (sgn * sa <= lane), near_side)
        paint |= outer((-sgn * sa >= 0.15) & (-sgn * sa <= lane), far_side)
    np.copyto(lum, 0.80 + 0.06 * _noise(rng, nz, nx, 4), where=paint)
    mat[paint] = M_PAINT
    del paint

    # manholes on the roads
    for _ in range(int(rng.integers(4, 8))):
        along = rng.uniform(R + 6.0, min(px, pz) / 2 - 1.5) * rng.choice([-1.0, 1.0])
        lat = rng.uniform(-R + 1.0, R - 1.0)
        cx, cz = (lat, along) if rng.random() < 0.5 else (along, lat)
        rad = 0.35
        c0, r0 = int(round((cx % px) / t)), int(round((cz % pz) / t))
        k = int(rad / t) + 3
        if k <= c0 < nx - k and k <= r0 < nz - k:
            yy, xx = np.mgrid[-k : k + 1, -k : k + 1].astype(np.float32) * t
            rr = np.hypot(xx, yy)
            patch = lum[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1]
            grid = ((np.floor(xx / 0.06) + np.floor(yy / 0.06)) % 2).astype(np.float32)
            np.copyto(patch, 0.20 + 0.08 * grid, where=rr < rad)
            np.copyto(patch, np.float32(0.12), where=(rr >= rad) & (rr < rad + 0.05))
            mat[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1][rr < rad + 0.05] = M_ASPH

    lum *= 1.0 + 0.05 * _noise(rng, nz, nx, 320)
    lum *= 255.0
    chans = [cv2.multiply(lum, tints[:, c][mat]) for c in range(3)]
    u8 = cv2.merge([np.clip(ch + 0.5, 0, 255).astype(np.uint8) for ch in chans])
    return Texture(levels=_pyramid(u8), texel_m=float(t))


_BRICK_COLOURS = [(0.55, 0.25, 0.18), (0.62, 0.36, 0.24), (0.70, 0.58, 0.40), (0.45, 0.22, 0.17),
                  (0.60, 0.30, 0.22)]
_PLASTER_COLOURS = [(0.82, 0.76, 0.62), (0.70, 0.72, 0.70), (0.80, 0.66, 0.55), (0.62, 0.68, 0.74),
                    (0.85, 0.82, 0.74), (0.72, 0.60, 0.48)]
_STONE_COLOURS = [(0.66, 0.62, 0.55), (0.58, 0.58, 0.57)]
_PANEL_COLOURS = [(0.50, 0.54, 0.58), (0.64, 0.64, 0.62), (0.38, 0.42, 0.46)]
_FRAME_COLOURS = [(0.92, 0.92, 0.90), (0.20, 0.20, 0.22), (0.40, 0.28, 0.18), (0.85, 0.85, 0.80)]


def _masonry(height: np.ndarray, along: np.ndarray, cells: np.ndarray, base: np.ndarray,
             blocks: tuple[int, int], shade: tuple[float, float], joint_m: float,
             joint_colour: np.ndarray) -> np.ndarray:
    """Running-bond blocks (rows x blocks per 12.8 m x 24 m tile) with joints: (H, W, 3)."""
    bh, bl = 12.8 / blocks[0], 24.0 / blocks[1]
    br = np.floor(height / bh).astype(np.int64)
    a = (along[None, :] + ((br % 2) * (bl / 2))[:, None]) % 24.0
    v = cells[br[:, None] % 256, np.floor(a / bl).astype(np.int64) % 256]
    col = base[None, None, :] * (shade[0] + shade[1] * v)[:, :, None]
    joint = ((height % bh) < joint_m)[:, None] | ((a % bl) < joint_m)
    np.copyto(col, joint_colour, where=joint[:, :, None])
    return col


def _facade_texture(rng: np.random.Generator, wall: str) -> Texture:
    """A 24 m x 12.8 m facade tile (4 storeys of 3.2 m, 6-10 window bays)."""
    H, W = _FACADE_TILE
    t = FACADE_TEXEL_M
    rows = np.arange(H, dtype=np.float32)
    cols = np.arange(W, dtype=np.float32)
    height = (H - rows) * t  # row 0 (top) is 12.8 m ≡ 0 by wrapping; bottom row just above ground
    along = cols * t
    cells = _cell_values(rng)
    if wall == "brick":
        base = np.array(_BRICK_COLOURS[rng.integers(len(_BRICK_COLOURS))], np.float32)
        col = _masonry(height, along, cells, base, (170, 106), (0.78, 0.44), t,
                       np.array([0.72, 0.70, 0.66], np.float32))
    elif wall == "stone":
        base = np.array(_STONE_COLOURS[rng.integers(len(_STONE_COLOURS))], np.float32)
        col = _masonry(height, along, cells, base, (32, 40), (0.85, 0.3), 1.5 * t, base * 0.6)
    elif wall == "panel":
        base = np.array(_PANEL_COLOURS[rng.integers(len(_PANEL_COLOURS))], np.float32)
        pw = 24.0 / 20
        pi = np.floor(along / pw).astype(np.int64)
        st = np.floor(height / 1.6).astype(np.int64)
        v = cells[st[:, None] % 256, pi[None, :] % 256]
        col = base[None, None, :] * (0.9 + 0.2 * v)[:, :, None]
        joint = ((height % 1.6) < 1.5 * t)[:, None] | ((along % pw) < 1.5 * t)[None, :]
        np.copyto(col, base * 0.5, where=joint[:, :, None])
    else:  # plaster
        base = np.array(_PLASTER_COLOURS[rng.integers(len(_PLASTER_COLOURS))], np.float32)
        col = np.broadcast_to(base, (H, W, 3)).copy()
    grain = 0.05 * _noise(rng, H, W, 2) + 0.04 * _noise(rng, H, W, 40)
    col = col * (1.0 + grain)[:, :, None]

    n_bays = int(rng.choice([6, 8, 10]))
    bay = 24.0 / n_bays
    win_w = bay * rng.uniform(0.42, 0.62)
    win_h = rng.uniform(1.35, 1.85)
    sill_h = rng.uniform(0.8, 1.0)
    fw = rng.uniform(0.05, 0.09)
    frame = np.array(_FRAME_COLOURS[rng.integers(len(_FRAME_COLOURS))], np.float32)
    mullion = rng.random() < 0.7
    cornice = rng.random() < 0.5
    hs = height % _STOREY_M  # height within the storey
    storey = np.floor(height / _STOREY_M).astype(np.int64) % 4
    xb = (along % bay) - bay / 2  # offset from the bay centre
    bay_i = np.floor(along / bay).astype(np.int64)
    in_x = np.abs(xb) <= win_w / 2
    in_y = (hs >= sill_h) & (hs <= sill_h + win_h)
    win = in_y[:, None] & in_x[None, :]
    inner_x = np.abs(xb) <= win_w / 2 - fw
    inner_y = (hs >= sill_h + fw) & (hs <= sill_h + win_h - fw)
    glass = inner_y[:, None] & inner_x[None, :]
    # glass: dark, lighter towards the top (sky reflection), per-window variation, curtains
    wv = cells[storey[:, None] * 17 % 256, bay_i[None, :] % 256]
    rel = np.clip((hs - sill_h) / win_h, 0.0, 1.0)
    g = (0.10 + 0.22 * rel)[:, None] + 0.12 * (wv - 0.5)
    gcol = g[:, :, None] * np.array([0.85, 0.95, 1.1], np.float32)
    curtain = (wv > 0.72) & (rel[:, None] > 0.55)
    cur_col = np.array([0.78, 0.72, 0.60], np.float32) * (0.7 + 0.4 * wv)[:, :, None]
    np.copyto(gcol, cur_col, where=curtain[:, :, None])
    lit = (wv < 0.08)
    np.copyto(gcol, np.array([0.95, 0.85, 0.55], np.float32), where=lit[:, :, None])
    if mullion:
        mv = (np.abs(xb) <= fw * 0.45)[None, :] | (np.abs(hs - (sill_h + 0.62 * win_h)) <= fw * 0.45)[:, None]
        np.copyto(gcol, frame, where=mv[:, :, None])
    np.copyto(col, frame, where=win[:, :, None])
    np.copyto(col, gcol, where=glass[:, :, None])
    wide = (np.abs(xb) <= win_w / 2 + 0.09)[None, :]
    sill = ((hs >= sill_h - 0.09) & (hs < sill_h))[:, None] & wide
    np.copyto(col, np.array([0.86, 0.85, 0.82], np.float32), where=sill[:, :, None])
    shade_band = ((hs >= sill_h - 0.14) & (hs < sill_h - 0.09))[:, None] & wide
    np.copyto(col, col * 0.6, where=shade_band[:, :, None])
    top_h = sill_h + win_h
    lintel = ((hs > top_h) & (hs <= top_h + 0.12))[:, None] & (np.abs(xb) <= win_w / 2 + 0.05)[None, :]
    np.copyto(col, col * 0.72, where=lintel[:, :, None])
    if cornice:  # a light band with a shadow line under it at the top of every storey
        band = np.broadcast_to((hs >= _STOREY_M - 0.22)[:, None, None], col.shape)
        stone = np.array([0.80, 0.78, 0.74], np.float32) * (1 + 0.04 * _noise(rng, H, W, 3))[:, :, None]
        np.copyto(col, stone, where=band)
        edge = np.broadcast_to(((hs >= _STOREY_M - 0.26) & (hs < _STOREY_M - 0.22))[:, None, None], col.shape)
        np.copyto(col, col * 0.55, where=edge)
    return _to_texture(np.clip(col, 0.0, 1.0), t)


def _vehicle_texture(rng: np.random.Generator, van: bool) -> Texture:
    """Neutral vehicle side texture (256 x 128 at 1/40 m): body, windows, wheels.

    Horizontal origin = the box's min edge, rows = height above ground.
    """
    H, W = 128, 256
    t = FACADE_TEXEL_M
    height = (H - np.arange(H, dtype=np.float32)) * t
    height[0] = 0.0  # row 0 is the wrap of the ground line
    along = np.arange(W, dtype=np.float32) * t
    body = np.float32(0.78)
    col = np.full((H, W), body, np.float32) * (1.0 + 0.03 * _noise(rng, H, W, 30))
    col = col * (0.9 + 0.15 * np.clip(height / 1.2, 0, 1))[:, None]
    col[(height < 0.28)] *= 0.25
    if van:
        wmask = ((height > 1.15) & (height < 1.75))[:, None] & ((along > 0.25) & (along < 1.2))[None, :]
        stripe = ((height > 0.85) & (height < 0.97))[:, None] & np.ones((1, W), bool)
        col = np.where(stripe, col * 0.45, col)
        door = (np.abs(along - 1.5) < 0.02)[None, :] & ((height > 0.3) & (height < 1.8))[:, None]
        col = np.where(door, 0.2, col)
    else:
        wmask = ((height > 0.98) & (height < 1.36))[:, None] & ((along > 0.55) & (along < 3.55))[None, :]
        pillars = (np.abs(along - 1.6) < 0.07) | (np.abs(along - 2.65) < 0.07)
        wmask &= ~pillars[None, :]
        door = ((np.abs(along - 1.45) < 0.015) | (np.abs(along - 2.7) < 0.015))[None, :] & \
               ((height > 0.32) & (height < 0.98))[:, None]
        col = np.where(door, 0.25, col)
        handle = ((np.abs(along - 1.75) < 0.08) | (np.abs(along - 2.95) < 0.08))[None, :] & \
                 (np.abs(height - 0.85) < 0.02)[:, None]
        col = np.where(handle, 0.35, col)
    glass = (0.10 + 0.18 * np.clip((height - 0.95) / 0.8, 0, 1))[:, None] * np.ones((1, W), np.float32)
    col = np.where(wmask, glass, col)
    img = np.repeat(col[:, :, None], 3, axis=2)
    img = np.where(wmask[:, :, None], img * np.array([0.8, 0.9, 1.1], np.float32), img)
    for wx in ((0.85, 3.45) if not van else (0.9, 4.6)):
        rr = np.hypot(along[None, :] - wx, height[:, None] - 0.33)
        img = np.where((rr < 0.32)[:, :, None], 0.06, img)
        img = np.where((rr < 0.18)[:, :, None], 0.55, img)
        img = np.where((rr < 0.05)[:, :, None], 0.25, img)
    # lamps at the box's start edge (where the other end falls depends on the length)
    for ex in (0.0, 0.12):
        lm = (np.abs(along - ex) < 0.08)[None, :] & ((height > 0.6) & (height < 0.8))[:, None]
        img = np.where(lm[:, :, None], np.array([0.9, 0.3, 0.2], np.float32), img)
    return _to_texture(np.clip(img, 0.0, 1.0), t)


def _plain_texture(rng: np.random.Generator, size: int, texel_m: float, base: tuple[float, float, float],
                   amp: float, cell: float, streaks: bool = False) -> Texture:
    """Square tiling texture: base colour modulated by two noise octaves."""
    n = amp * _noise(rng, size, size, cell) + 0.6 * amp * _noise(rng, size, size, 2)
    if streaks:  # vertical streaks (constant down the rows)
        s = _noise(rng, 8, size, 2)
        n = n + 0.06 * np.repeat(s[:1], size, axis=0)
    img = np.asarray(base, np.float32)[None, None, :] * (1.0 + n)[:, :, None]
    return _to_texture(np.clip(img, 0, 1), texel_m)


def _cloud_map(rng: np.random.Generator) -> np.ndarray:
    """(128, 512) float32 soft cloud density in [0, 1], periodic in azimuth."""
    h, w = 128, 512
    n = 0.6 * _noise(rng, h, w, 48) + 0.3 * _noise(rng, h, w, 16) + 0.15 * _noise(rng, h, w, 6)
    d = np.clip((n - 0.1) / 1.1, 0.0, 1.0)
    return (d * d * (3 - 2 * d)).astype(np.float32)


# ---------------------------------------------------------------------- world


def _inset(rng: np.random.Generator, street_side: bool) -> float:
    """Setback from a street (often 0) or a small gap to a neighbour (often 0)."""
    if street_side:
        return 0.0 if rng.random() < 0.4 else float(rng.uniform(0.2, 1.5))
    return 0.0 if rng.random() < 0.6 else float(rng.uniform(0.3, 1.5))


def _ground_box(lat: float, along: float, size_lat: float, size_along: float, height: float,
                lateral_is_x: bool) -> tuple[float, ...]:
    """Box standing on the ground centred at (lateral, along) of a street."""
    l0, l1 = lat - size_lat / 2, lat + size_lat / 2
    a0, a1 = along - size_along / 2, along + size_along / 2
    if lateral_is_x:
        return (l0, -height, a0, l1, 0.0, a1)
    return (a0, -height, l0, a1, 0.0, l1)


def make_world(seed: int, extent_m: float = 600.0) -> World:
    """Build the deterministic world for ``seed`` covering about ``extent_m`` square
    (centred on the origin). Takes ~1 s (mostly the ground texture)."""
    ss = np.random.SeedSequence([int(seed), 0x5EED5])
    r_layout, r_tex = (np.random.default_rng(s) for s in ss.spawn(2))
    R = float(r_layout.uniform(6.0, 8.0))
    ws = float(r_layout.uniform(3.0, 4.0))
    px = 2.0 * round((2 * R + r_layout.uniform(50.0, 70.0)) / 2.0)
    pz = 2.0 * round((2 * R + r_layout.uniform(50.0, 70.0)) / 2.0)
    lane_off = (R - PARKING_LANE_M) / 2.0
    ox = float(r_layout.uniform(-px / 2, px / 2))
    oz = float(r_layout.uniform(-pz / 2, pz / 2))
    half = extent_m / 2.0
    i_lo, i_hi = math.ceil((-half - ox) / px), math.floor((half - ox) / px)
    j_lo, j_hi = math.ceil((-half - oz) / pz), math.floor((half - oz) / pz)

    # textures: 0 ground, 1..6 facades, 7 roof, 8 car, 9 van, 10 pole, 11 paint/metal top
    walls = ["brick", "plaster", "brick", "stone", "panel", "brick"]
    tex: list[Texture] = [_ground_texture(r_tex, px, pz, R, ws)]
    fac_ids = []
    for w in walls:
        fac_ids.append(len(tex))
        tex.append(_facade_texture(r_tex, w))
    roof_id = len(tex)
    tex.append(_plain_texture(r_tex, 256, 1.0 / 16, (0.42, 0.40, 0.38), 0.12, 12))
    car_id = len(tex)
    tex.append(_vehicle_texture(r_tex, van=False))
    van_id = len(tex)
    tex.append(_vehicle_texture(r_tex, van=True))
    pole_id = len(tex)
    tex.append(_plain_texture(r_tex, 64, 1.0 / 64, (0.55, 0.56, 0.58), 0.10, 8, streaks=True))
    top_id = len(tex)
    tex.append(_plain_texture(r_tex, 128, 1.0 / 32, (0.78, 0.78, 0.78), 0.05, 16))
    clouds = _cloud_map(r_tex)

    boxes: list[tuple[float, ...]] = []
    kinds: list[int] = []
    side: list[int] = []
    top: list[int] = []
    offs: list[tuple[float, float]] = []
    tints: list[tuple[float, float, float]] = []

    def add(b: tuple[float, ...], k: int, s: int, tp: int, off: tuple[float, float],
            tint: tuple[float, float, float]) -> None:
        boxes.append(b)
        kinds.append(k)
        side.append(s)
        top.append(tp)
        offs.append(off)
        tints.append(tint)

    rng = r_layout
    inset = R + ws
    # buildings
    for i in range(i_lo, i_hi):
        for j in range(j_lo, j_hi):
            x0, x1 = ox + i * px + inset, ox + (i + 1) * px - inset
            z0, z1 = oz + j * pz + inset, oz + (j + 1) * pz - inset
            along_x = rng.random() < 0.5  # strips along x (rows split in z), else transposed
            a0, a1, b0, b1 = (x0, x1, z0, z1) if along_x else (z0, z1, x0, x1)
            cuts = [a0]
            while a1 - cuts[-1] > 26.0:
                cuts.append(cuts[-1] + rng.uniform(8.0, 20.0))
            if a1 - cuts[-1] > 14.0:
                cuts.append((cuts[-1] + a1) / 2.0)
            cuts.append(a1)
            bm = b0 + (b1 - b0) * rng.uniform(0.38, 0.62)
            for k in range(len(cuts) - 1):
                for (c0, c1) in ((b0, bm), (bm, b1)):
                    if rng.random() < 0.06:
                        continue  # an empty lot
                    lo_a, hi_a = cuts[k], cuts[k + 1]
                    lo_b, hi_b = c0, c1
                    # setbacks on street sides, small gaps between neighbours
                    lo_a += _inset(rng, k == 0)
                    hi_a -= _inset(rng, k == len(cuts) - 2)
                    lo_b += _inset(rng, c0 == b0)
                    hi_b -= _inset(rng, c1 == b1)
                    if hi_a - lo_a < 3.0 or hi_b - lo_b < 3.0:
                        continue
                    h = float(rng.uniform(6.0, 30.0))
                    if along_x:
                        bx = (lo_a, -h, lo_b, hi_a, 0.0, hi_b)
                    else:
                        bx = (lo_b, -h, lo_a, hi_b, 0.0, hi_a)
                    style = fac_ids[int(rng.integers(len(fac_ids)))]
                    g = float(rng.uniform(0.88, 1.1))
                    tint = tuple(float(g * rng.uniform(0.95, 1.05)) for _ in range(3))
                    off = (float(rng.uniform(0, 24.0)), float(rng.uniform(0, 24.0)))
                    add(bx, KIND_BUILDING, style, roof_id, off, (tint[0], tint[1], tint[2]))

    paints = [(1.1, 0.25, 0.2), (0.3, 0.45, 1.0), (1.15, 1.15, 1.15), (0.35, 0.35, 0.37),
              (0.85, 0.88, 0.92), (0.3, 0.6, 0.35), (1.1, 0.9, 0.4), (0.55, 0.3, 0.25)]
    park_lat = R - 1.1

    def street_side_objects(centre: float, a_start: float, a_end: float, lateral_is_x: bool) -> None:
        """Parked vehicles and sidewalk poles/bins along one street segment."""
        for sgn in (-1.0, 1.0):
            a = a_start + rng.uniform(0.0, 6.0)
            while True:
                van = rng.random() < 0.15
                ln = rng.uniform(4.8, 6.0) if van else rng.uniform(3.8, 4.8)
                wd = rng.uniform(1.9, 2.1) if van else rng.uniform(1.7, 1.9)
                ht = rng.uniform(2.0, 2.6) if van else rng.uniform(1.4, 1.6)
                if a + ln > a_end:
                    break
                if rng.random() < 0.7:
                    lat = centre + sgn * (park_lat + rng.uniform(-0.1, 0.1))
                    l0, l1 = lat - wd / 2, lat + wd / 2
                    if lateral_is_x:
                        bx = (l0, -ht, a, l1, 0.0, a + ln)
                        off = (-l0, -a)
                    else:
                        bx = (a, -ht, l0, a + ln, 0.0, l1)
                        off = (-a, -l0)
                    p = paints[int(rng.integers(len(paints)))] if not van else (1.15, 1.15, 1.12)
                    add(bx, KIND_VAN if van else KIND_CAR, van_id if van else car_id, top_id, off, p)
                a += ln + rng.uniform(0.8, 3.0) + (rng.uniform(3.0, 12.0) if rng.random() < 0.3 else 0.0)
            # poles and bins on the sidewalk
            a = a_start - PARKING_CLEAR_M + 5.0 + rng.uniform(0, 8.0)
            while a < a_end + PARKING_CLEAR_M - 5.0:
                if rng.random() < 0.75:
                    s = rng.uniform(0.16, 0.26)
                    lat = centre + sgn * (R + 0.6 + s / 2)
                    hgt = rng.uniform(3.0, 6.5)
                    bx = _ground_box(lat, a, s, s, hgt, lateral_is_x)
                    g = rng.uniform(0.7, 1.1)
                    off = (rng.uniform(0, 1), rng.uniform(0, 1))
                    add(bx, KIND_POLE, pole_id, top_id, off, (g, g, g * 1.02))
                else:
                    s, d = rng.uniform(0.5, 0.9), rng.uniform(0.5, 0.8)
                    lat = centre + sgn * (R + 1.0 + d / 2)
                    hgt = rng.uniform(0.9, 1.4)
                    bx = _ground_box(lat, a, d, s, hgt, lateral_is_x)
                    tint = [(0.4, 0.75, 0.45), (0.6, 0.6, 0.65), (0.9, 0.6, 0.3)][int(rng.integers(3))]
                    add(bx, KIND_BIN, pole_id, top_id, (0.0, 0.0), tint)
                a += rng.uniform(10.0, 22.0)

    clear = R + PARKING_CLEAR_M
    for i in range(i_lo, i_hi + 1):
        for j in range(j_lo, j_hi):
            street_side_objects(ox + i * px, oz + j * pz + clear, oz + (j + 1) * pz - clear, True)
    for j in range(j_lo, j_hi + 1):
        for i in range(i_lo, i_hi):
            street_side_objects(oz + j * pz, ox + i * px + clear, ox + (i + 1) * px - clear, False)

    return World(
        seed=int(seed), extent_m=float(extent_m), period_x=px, period_z=pz, origin_x=ox, origin_z=oz,
        road_half_width=R, sidewalk_width=ws, lane_offset=lane_off,
        street_i=(i_lo, i_hi), street_j=(j_lo, j_hi),
        boxes=np.asarray(boxes, dtype=np.float64).reshape(-1, 6),
        kind=np.asarray(kinds, dtype=np.int8), side_tex=np.asarray(side, dtype=np.int16),
        top_tex=np.asarray(top, dtype=np.int16), tex_offset=np.asarray(offs, dtype=np.float64).reshape(-1, 2),
        tint=np.asarray(tints, dtype=np.float32).reshape(-1, 3), textures=tuple(tex), ground_tex=0,
        clouds=clouds,
    )


# ---------------------------------------------------------------------- routes


@dataclass(frozen=True)
class _Curve:
    """A 90-degree right turn in a local frame (start (0, 0), heading +z, ending heading +x):
    clothoid (curvature 0 -> 1/r), circular arc, clothoid (1/r -> 0). Arrays are (n,)."""

    s: np.ndarray
    x: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    kappa: np.ndarray
    tangent: float  # distance from the start (and from the end) to the corner of the two lines

    @property
    def length(self) -> float:
        return float(self.s[-1])


def _turn_curve(radius: float, ramp: float, ds: float = 0.01) -> _Curve:
    """Numerically integrated transition-curve turn; ``ramp`` = clothoid length (m)."""
    ramp = min(ramp, 0.9 * radius * math.pi / 2)
    total = radius * math.pi / 2 + ramp  # 2 ramps + arc of r * (pi/2 - ramp / r)
    n = int(math.ceil(total / ds)) + 1
    s = np.linspace(0.0, total, n)
    kap = np.clip(s / ramp, 0.0, 1.0) * np.clip((total - s) / ramp, 0.0, 1.0) / radius
    h = np.diff(s)
    yaw = np.concatenate([[0.0], np.cumsum(0.5 * (kap[1:] + kap[:-1]) * h)])
    scale = (math.pi / 2) / yaw[-1]
    yaw *= scale
    kap *= scale
    sy, cy = np.sin(yaw), np.cos(yaw)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (sy[1:] + sy[:-1]) * h)])
    z = np.concatenate([[0.0], np.cumsum(0.5 * (cy[1:] + cy[:-1]) * h)])
    return _Curve(s=s, x=x, z=z, yaw=yaw, kappa=kap, tangent=float(0.5 * (z[-1] + x[-1])))


@dataclass(frozen=True)
class _Seg:
    s0: float
    length: float
    x0: float
    z0: float
    yaw0: float
    curve: _Curve | None = None  # None: straight
    sign: float = 1.0  # +1 right turn, -1 left turn (mirrored curve)


def _eval_path(segs: list[_Seg], s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """s: (N,) arc length -> x, z, yaw (unwrapped), kappa (signed, > 0 right), each (N,)."""
    starts = np.array([g.s0 for g in segs])
    idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(segs) - 1)
    x = np.empty_like(s)
    z = np.empty_like(s)
    yaw = np.empty_like(s)
    kap = np.zeros_like(s)
    for k in np.unique(idx):
        g = segs[int(k)]
        m = idx == k
        ds = s[m] - g.s0
        fx, fz = math.sin(g.yaw0), math.cos(g.yaw0)  # forward
        rx, rz = fz, -fx  # right
        if g.curve is None:
            x[m] = g.x0 + ds * fx
            z[m] = g.z0 + ds * fz
            yaw[m] = g.yaw0
        else:
            c = g.curve
            dsc = np.clip(ds, 0.0, c.length)
            lx = g.sign * np.interp(dsc, c.s, c.x)
            lz = np.interp(dsc, c.s, c.z)
            x[m] = g.x0 + lx * rx + lz * fx
            z[m] = g.z0 + lx * rz + lz * fz
            yaw[m] = g.yaw0 + g.sign * np.interp(dsc, c.s, c.yaw)
            kap[m] = g.sign * np.interp(dsc, c.s, c.kappa)
    return x, z, yaw, kap


_DIRS = ((0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0))  # heading index -> (dx, dz): N, E, S, W


def make_route(world: World, seed: int, n_frames: int, fps: float = 10.0, *,
               stops: bool = True) -> Trajectory:
    """A deterministic drive through ``world``'s streets in the right-hand lane.

    Straight runs and 90-degree left and right turns at intersections (a clothoid
    easing into a circular arc and out again, so the yaw rate is continuous). Cruise
    speeds are drawn per stretch (6-12 m/s, sometimes 3.5-6), turns are taken at
    <= 4.5 m/s; accelerations up to 2 m/s^2, braking up to 2.5 m/s^2, smoothed over
    0.5 s so the acceleration is continuous. The first turns are one left and one
    right (random order, each at the first intersection that allows it). With
    ``stops`` and ``n_frames >= 60`` the vehicle halts before the stop line of the
    first intersection (and of later ones with probability 0.3) with speed exactly 0
    for >= 1.2 s; otherwise it never stops. Only the lane is driven, which the world
    keeps free of boxes. Deterministic in (world.seed, seed, n_frames, fps, stops).
    """
    if n_frames < 1:
        raise InvalidValueError("n_frames must be >= 1")
    rng = np.random.default_rng(np.random.SeedSequence([int(world.seed), int(seed), 0xD21E]))
    R, L = world.road_half_width, world.lane_offset
    r_right, r_left = R - L + 3.0, R + L - 1.0
    curve_r, curve_l = _turn_curve(r_right, 4.0), _turn_curve(r_left, 4.0)
    duration = (n_frames - 1) / fps
    with_stops = stops and n_frames >= 60
    need_len = 12.5 * (duration + 2.0) + 80.0

    i_lo, i_hi = world.street_i[0] + 1, world.street_i[1] - 1
    j_lo, j_hi = world.street_j[0] + 1, world.street_j[1] - 1
    if i_hi - i_lo < 1 or j_hi - j_lo < 1:
        raise InvalidValueError("world too small for a route")

    def inside(i: int, j: int) -> bool:
        return i_lo <= i <= i_hi and j_lo <= j <= j_hi

    # start: a node and a heading whose previous node is also inside
    while True:
        ni, nj = int(rng.integers(i_lo, i_hi + 1)), int(rng.integers(j_lo, j_hi + 1))
        h = int(rng.integers(4))
        if inside(ni - int(_DIRS[h][0]), nj - int(_DIRS[h][1])):
            break
    if with_stops:
        d_stop = rng.uniform(5.0, 10.0) if n_frames < 300 else rng.uniform(10.0, 35.0)
        D = d_stop + STOP_SETBACK_M
    else:
        D = rng.uniform(8.0, 30.0)

    cx, cz = world.street_x(ni), world.street_z(nj)
    yaw = h * math.pi / 2
    dx, dz = _DIRS[h]
    rx, rz = dz, -dx  # right vector
    px_, pz_ = cx + L * rx - (R + D) * dx, cz + L * rz - (R + D) * dz  # start position
    segs: list[_Seg] = []
    s_cur = 0.0
    stop_s: list[float] = []
    cruise: list[tuple[float, float]] = []  # (s_from, cruise speed) breakpoints
    turn_limits: list[tuple[float, float, float]] = []  # (s_from, s_to, v_max)

    def pick_cruise(s_from: float) -> None:
        v = rng.uniform(6.0, 12.0) if rng.random() < 0.85 else rng.uniform(3.5, 6.0)
        cruise.append((s_from, float(v)))

    pick_cruise(0.0)
    pending: list[int] = [int(rng.choice([-1, 1]))]  # turn directions still owed: one L and one R first
    pending.append(-pending[0])
    k = 0
    while True:
        # current position (px_, pz_) lies on the incoming lane of node (ni, nj), heading h
        cx, cz = world.street_x(ni), world.street_z(nj)
        dx, dz = _DIRS[h]
        along_pos = (px_ - cx) * dx + (pz_ - cz) * dz
        if with_stops and (k == 0 or rng.random() < 0.3):
            stop_s.append(s_cur + (-(R + STOP_SETBACK_M) - along_pos))
        options = [t for t in (-1, 0, 1) if inside(ni + _DIRS[(h + t) % 4][0], nj + _DIRS[(h + t) % 4][1])]
        owed = [t for t in pending if t in options]
        if owed:
            turn = owed[0]
            pending.remove(turn)
        else:
            p = np.array([0.4 if t == 0 else 0.3 for t in options])
            turn = int(rng.choice(options, p=p / p.sum()))
        if turn != 0:
            curve = curve_r if turn > 0 else curve_l
            rx, rz = dz, -dx
            qx = cx + L * rx - turn * L * dx  # corner of the incoming and outgoing lane lines
            qz = cz + L * rz - turn * L * dz
            tx, tz = qx - curve.tangent * dx, qz - curve.tangent * dz  # curve entry
            ln = (tx - px_) * dx + (tz - pz_) * dz
            if ln > 1e-9:
                segs.append(_Seg(s_cur, ln, px_, pz_, yaw))
                s_cur += ln
            segs.append(_Seg(s_cur, curve.length, tx, tz, yaw, curve, float(turn)))
            v_turn = min(4.5, math.sqrt(2.0 * (r_right if turn > 0 else r_left)))  # ~2 m/s^2 lateral
            turn_limits.append((s_cur, s_cur + curve.length, v_turn))
            s_cur += curve.length
            h = (h + turn) % 4
            yaw += turn * math.pi / 2
            ndx, ndz = _DIRS[h]
            px_, pz_ = qx + curve.tangent * ndx, qz + curve.tangent * ndz
            pick_cruise(s_cur)
        elif rng.random() < 0.5:
            pick_cruise(s_cur + max(0.0, -along_pos))  # new cruise speed past the intersection
        dxh, dzh = _DIRS[h]
        ni, nj = ni + int(dxh), nj + int(dzh)
        k += 1
        if s_cur + abs((world.street_x(ni) - px_) * dxh + (world.street_z(nj) - pz_) * dzh) > need_len:
            break
    segs.append(_Seg(s_cur, need_len * 2.0 + 200.0, px_, pz_, yaw))

    # speed limit profile over s: cruise plateaus, turn limits, backward braking pass
    a_acc, a_dec = 2.0, 2.5
    ds = 0.05
    total = segs[-1].s0 + segs[-1].length
    sg = np.arange(0.0, total, ds)
    vmax = np.full(sg.shape, 12.0)
    bp = np.array([c[0] for c in cruise])
    vc = np.array([c[1] for c in cruise])
    vmax = vc[np.clip(np.searchsorted(bp, sg, side="right") - 1, 0, len(vc) - 1)]
    for (s0, s1, vt) in turn_limits:
        vmax[(sg >= s0 - 1.0) & (sg <= s1 + 1.0)] = np.minimum(vmax[(sg >= s0 - 1.0) & (sg <= s1 + 1.0)], vt)
    g = vmax ** 2 + 2.0 * a_dec * sg
    vprof = np.sqrt(np.maximum(np.minimum.accumulate(g[::-1])[::-1] - 2.0 * a_dec * sg, 0.0))

    # time simulation (sub-steps); stops are held for 1.7-2.6 s
    sub = 10
    hstep = 1.0 / (fps * sub)
    half_win = int(round(0.25 / hstep))
    n_steps = (n_frames - 1) * sub + 1 + 2 * half_win
    v_raw = np.zeros(n_steps)
    s_raw = np.zeros(n_steps)
    s_pos, v = 0.0, float(vprof[0])
    if stop_s:
        v = min(v, math.sqrt(2.0 * a_dec * max(stop_s[0], 0.0)))
    stop_i = 0
    hold = 0.0
    # the raw series starts half_win steps before t = 0 so the smoothing window is centred
    for n in range(n_steps):
        if hold > 0.0:
            hold -= hstep
            v = 0.0
            if hold <= 0.0:
                stop_i += 1
        else:
            lim = vprof[min(int(s_pos / ds), len(vprof) - 1)]
            if stop_i < len(stop_s):
                rem = stop_s[stop_i] - s_pos
                lim = min(lim, math.sqrt(2.0 * a_dec * max(rem, 0.0)))
                if rem < 0.005 or (rem < 0.05 and v < 0.05):
                    s_pos = max(s_pos, stop_s[stop_i]) if rem < 0 else stop_s[stop_i]
                    v = 0.0
                    hold = float(rng.uniform(1.7, 2.6))
                    v_raw[n], s_raw[n] = 0.0, s_pos
                    continue
            v = max(min(v + a_acc * hstep, lim), 0.0)
            s_pos += v * hstep
        v_raw[n], s_raw[n] = v, s_pos
    # centred moving average (0.5 s): continuous acceleration; exact zeros survive
    ker = np.ones(2 * half_win + 1) / (2 * half_win + 1)
    v_s = np.convolve(v_raw, ker, mode="valid")
    zero_win = np.convolve((v_raw > 0).astype(np.float64), np.ones(2 * half_win + 1), mode="valid") == 0
    v_s[zero_win] = 0.0
    v_s = np.maximum(v_s, 0.0)
    # trapezoid integral from the simulated position at t = 0; increments are exactly
    # 0.0 while stopped, so the position holds exactly
    s_s = s_raw[half_win] + np.concatenate([[0.0], np.cumsum(0.5 * (v_s[1:] + v_s[:-1]) * hstep)])
    s_f = s_s[::sub][:n_frames]
    v_f = v_s[::sub][:n_frames]
    x, z, yw, kap = _eval_path(segs, s_f)
    yaw_w = np.angle(np.exp(1j * yw))
    return Trajectory(
        times=np.arange(n_frames, dtype=np.float64) / fps,
        position=np.stack([x, z], axis=1),
        yaw=yaw_w.astype(np.float64),
        speed=v_f.astype(np.float64),
        yaw_rate=(kap * v_f).astype(np.float64),
    )
