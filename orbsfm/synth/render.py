"""CPU ray casting of a :class:`~orbsfm.synth.scene.World`: albedo, exact depth, lighting.

Camera conventions: ``T_wc`` is a 4x4 camera-to-world pose (OpenCV/KITTI camera
axes: x right, y down, z forward). Pixel (u, v) has integer coordinates at pixel
centres; its ray is ``K^-1 [u, v, 1]`` (camera z = 1), so the ray parameter at a
hit equals the z-depth. K must have zero skew.

Rendering: the ground plane y = 0 (or the terrain's height field,
:mod:`orbsfm.synth.terrain`, bracketed and bisected) is intersected for every pixel;
boxes near the camera (default 200 m) that survive frustum culling are drawn face
by face over each face's projected screen bounding box (ray-plane intersection for
those pixels only, z-test against the depth buffer, faces crossing the near plane
are clipped in camera space first). Textures are sampled bilinearly
(``cv2.remap``, wrapping) from the nearest mip level to the per-pixel footprint
``depth / (f |cos incidence|**COS_EXP)`` in texels. Everything except the sky is a surface
colour independent of the viewpoint; the sky is a function of ray direction only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from orbsfm.errors import InvalidValueError
from orbsfm.synth.scene import World

CONDITIONS = ("clone", "fog", "morning", "overcast", "sunset")

# normal classes
SKY, GROUND, POS_X, NEG_X, POS_Z, NEG_Z, TOP = 0, 1, 2, 3, 4, 5, 6
_CLASS_NORMALS = np.array(
    [[0, 0, 0], [0, -1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1], [0, -1, 0]], dtype=np.float64
)
# box-local face index -> normal class; local faces: 0 +x, 1 -x, 2 top (y = ymin), 4 +z, 5 -z
_LOCAL_CLASS = np.array([POS_X, NEG_X, TOP, 0, POS_Z, NEG_Z, 0, 0], dtype=np.uint8)

NEAR_M = 0.05
"""Near plane (camera z, metres): faces are clipped to it, nearer hits are dropped."""
EDGE_EPS_M = 1e-3
"""Faces are hit-tested 1 mm larger than the box so float32 rounding leaves no cracks."""
MIP_BIAS = 0.0
"""Added to the per-pixel mip level (before rounding to the nearest level)."""
COS_EXP = 0.75
"""Mip footprint ``depth / (f |cos incidence|**COS_EXP)`` in texels: 1.0 is the fully
isotropic (blurry at grazing angles) choice; 0.75 keeps grazing surfaces sharper at
the price of slight aliasing along the foreshortened direction."""


@dataclass
class Render:
    """One rendered view (unlit).

    albedo: (H, W, 3) float32 in [0, 1], unlit surface colour (sky: its daylight
    colour). depth: (H, W) float32 z-depth in metres, ``inf`` for sky.
    normal_class: (H, W) uint8: 0 sky, 1 ground (up), 2 +x facing, 3 -x facing,
    4 +z facing, 5 -z facing, 6 box top (up). ray_up: (H, W) float32 sine of the
    ray's elevation above the horizon. cloud: (H, W) float32 cloud density in
    [0, 1] (0 off the sky). box: (H, W) int32 row of ``World.boxes`` seen, -1 for
    ground and sky.
    """

    albedo: np.ndarray
    depth: np.ndarray
    normal_class: np.ndarray
    ray_up: np.ndarray
    cloud: np.ndarray
    box: np.ndarray | None = None  # (H, W) int32: the world box each pixel shows, -1 for ground and sky


def _face_planes(b: np.ndarray, cam: np.ndarray) -> list[tuple[int, int, float, np.ndarray]]:
    """Faces of box b (6,) facing camera centre cam (3,): [(local id, axis, plane coord, corners (4, 3))]."""
    x0, y0, z0, x1, y1, z1 = b
    out = []
    if cam[0] > x1:
        out.append((0, 0, x1, np.array([[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]])))
    elif cam[0] < x0:
        out.append((1, 0, x0, np.array([[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]])))
    if cam[1] < y0:
        out.append((2, 1, y0, np.array([[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]])))
    if cam[2] > z1:
        out.append((4, 2, z1, np.array([[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]])))
    elif cam[2] < z0:
        out.append((5, 2, z0, np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]])))
    return out


def _clip_near(poly: np.ndarray, near: float) -> np.ndarray:
    """Clip a convex polygon (n, 3) in camera coordinates to z >= near."""
    z = poly[:, 2].tolist()  # a few corners: Python's min and max cost a tenth of numpy's reductions
    if min(z) >= near:
        return poly
    if max(z) < near:
        return poly[:0]
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        pin, qin = p[2] >= near, q[2] >= near
        if pin:
            out.append(p)
        if pin != qin:
            a = (near - p[2]) / (q[2] - p[2])
            out.append(p + a * (q - p))
    return np.array(out)


def _visible_boxes(b: np.ndarray, K: np.ndarray, R: np.ndarray, cam: np.ndarray, width: int, height: int,
                   max_dist: float) -> np.ndarray:
    """Indices of boxes b (M, 6) within max_dist (horizontally) that intersect the view frustum, nearest first."""
    dx = np.maximum(np.maximum(b[:, 0] - cam[0], cam[0] - b[:, 3]), 0.0)
    dz = np.maximum(np.maximum(b[:, 2] - cam[2], cam[2] - b[:, 5]), 0.0)
    dist = np.hypot(dx, dz)
    idx = np.flatnonzero(dist <= max_dist)
    if len(idx) == 0:
        return idx
    bb = b[idx]
    corners = np.stack(
        [bb[:, [0 + 3 * i, 1 + 3 * j, 2 + 3 * k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)], axis=1
    )  # (n, 8, 3)
    pc = (corners - cam) @ R  # camera coordinates
    X, Y, Z = pc[..., 0], pc[..., 1], pc[..., 2]
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    m = 1.0
    out = (
        np.all(Z < NEAR_M, axis=1)
        | np.all(fx * X + (cx + 0.5 + m) * Z < 0, axis=1)
        | np.all(fx * X + (cx - width + 0.5 - m) * Z > 0, axis=1)
        | np.all(fy * Y + (cy + 0.5 + m) * Z < 0, axis=1)
        | np.all(fy * Y + (cy - height + 0.5 - m) * Z > 0, axis=1)
    )
    keep = idx[~out]
    return keep[np.argsort(dist[keep], kind="stable")]


def render(world: World, K: np.ndarray, T_wc: np.ndarray, width: int, height: int, *,
           max_dist: float = 200.0) -> Render:
    """Ray-cast ``world`` from camera pose ``T_wc`` (4, 4) with intrinsics ``K`` (3, 3).

    Returns a :class:`Render` of size (height, width). Boxes farther than
    ``max_dist`` (horizontal distance) are not drawn.
    """
    K = np.asarray(K, dtype=np.float64)
    T = np.asarray(T_wc, dtype=np.float64)
    R, cam = T[:3, :3], T[:3, 3]
    H, W = int(height), int(width)
    A = R @ np.linalg.inv(K)  # world ray direction = A @ [u, v, 1]
    u = np.arange(W, dtype=np.float64)
    v = np.arange(H, dtype=np.float64)
    D = [
        (A[k, 0] * u[None, :] + (A[k, 1] * v + A[k, 2])[:, None]).astype(np.float32) for k in range(3)
    ]  # world ray components, each (H, W)
    depth = np.full((H, W), np.inf, dtype=np.float32)
    face = np.full((H, W), -1, dtype=np.int32)  # -1 sky, 0 ground, 8 * (box + 1) + local face
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if world.terrain is None and cam[1] < 0.0:  # a flat ground (a terrain comes after the boxes)
            tg = np.float32(-cam[1]) / D[1]
            g = D[1] > 1e-7
            np.copyto(depth, tg, where=g)
            face[g] = 0
        c32 = cam.astype(np.float32)
        boxes = world.seated_boxes()
        for bi in _visible_boxes(boxes, K, R, cam, W, H, max_dist):
            b = boxes[bi]
            for local, axis, q, corners in _face_planes(b, cam):
                pc = _clip_near((corners - cam) @ R, NEAR_M)
                if len(pc) < 3:
                    continue
                uvw = pc @ K.T
                pu, pv = (uvw[:, 0] / uvw[:, 2]).tolist(), (uvw[:, 1] / uvw[:, 2]).tolist()
                u0, u1 = max(math.floor(min(pu)), 0), min(math.ceil(max(pu)), W - 1)
                v0, v1 = max(math.floor(min(pv)), 0), min(math.ceil(max(pv)), H - 1)
                if u1 < u0 or v1 < v0:
                    continue
                dview = depth[v0 : v1 + 1, u0 : u1 + 1]
                zmin = min(pc[:, 2].tolist())
                if float(dview.max()) <= zmin:
                    continue  # fully hidden behind nearer surfaces
                ax_b, ax_c = [a for a in (0, 1, 2) if a != axis]
                t = np.float32(q - cam[axis]) / D[axis][v0 : v1 + 1, u0 : u1 + 1]
                pb = c32[ax_b] + t * D[ax_b][v0 : v1 + 1, u0 : u1 + 1]
                pcc = c32[ax_c] + t * D[ax_c][v0 : v1 + 1, u0 : u1 + 1]
                m = (t < dview) & (t > NEAR_M)
                m &= (pb >= b[ax_b] - EDGE_EPS_M) & (pb <= b[ax_b + 3] + EDGE_EPS_M)
                m &= (pcc >= b[ax_c] - EDGE_EPS_M) & (pcc <= b[ax_c + 3] + EDGE_EPS_M)
                np.copyto(dview, t, where=m)
                face[v0 : v1 + 1, u0 : u1 + 1][m] = 8 * (int(bi) + 1) + local
        if world.terrain is not None:  # no ray is marched past the box it hits
            tg = world.terrain.intersect(cam, D, t_max=depth)
            g = tg < depth
            np.copyto(depth, tg, where=g)
            face[g] = 0
    albedo, ncls, ray_up, cloud = _texture(world, K, cam, D, depth, face)
    box = np.where(face > 0, (face >> 3) - 1, -1).astype(np.int32)
    return Render(albedo=albedo, depth=depth, normal_class=ncls, ray_up=ray_up, cloud=cloud, box=box)


_REMAP_COLS = 4096


def _remap_list(img: np.ndarray, mu: np.ndarray, mv: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping lookups of img at n points (mu, mv: (n,) float32) -> (n, C) or (n,)."""
    n = len(mu)
    if n <= _REMAP_COLS:
        o = cv2.remap(img, mu.reshape(1, -1), mv.reshape(1, -1), cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        return o.reshape((n,) + img.shape[2:])
    rows = -(-n // _REMAP_COLS)
    pad = rows * _REMAP_COLS - n
    mu2 = np.concatenate([mu, np.zeros(pad, np.float32)]).reshape(rows, _REMAP_COLS)
    mv2 = np.concatenate([mv, np.zeros(pad, np.float32)]).reshape(rows, _REMAP_COLS)
    o = cv2.remap(img, mu2, mv2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return o.reshape((rows * _REMAP_COLS,) + img.shape[2:])[:n]


def _texture(world: World, K: np.ndarray, cam: np.ndarray, D: list[np.ndarray], depth: np.ndarray,
             face: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    # One function on purpose: a per-pixel sampling kernel over a dozen (H, W) arrays; split,
    # each piece would take and return most of them.
    H, W = depth.shape
    f = math.sqrt(K[0, 0] * K[1, 1])
    fl = face.ravel()
    dx, dy, dz = (d.ravel() for d in D)
    norm = np.sqrt(dx * dx + dy * dy + dz * dz)
    ray_up = (-dy / norm).reshape(H, W)
    albedo = np.empty((H * W, 3), dtype=np.float32)
    ncls = np.zeros(H * W, dtype=np.uint8)

    hit = np.flatnonzero(fl >= 0)
    fh = fl[hit]
    t = depth.ravel()[hit]
    hx, hy, hz = dx[hit], dy[hit], dz[hit]
    X = cam[0] + t.astype(np.float64) * hx
    Y = cam[1] + t.astype(np.float64) * hy
    Z = cam[2] + t.astype(np.float64) * hz
    box = (fh >> 3) - 1
    local = fh & 7
    isg = fh == 0
    # texture ids and metric coordinates; defaults are the ground's (u = x, v = z)
    tex = np.full(len(hit), world.ground_tex, dtype=np.int32)
    um = X - world.origin_x
    vm = Z - world.origin_z
    cosi = np.abs(hy)
    ib = np.flatnonzero(~isg)
    if len(ib):
        bx, lc = box[ib], local[ib]
        top, fxm = lc == 2, lc <= 1  # top faces; faces normal to x
        tex[ib] = np.where(top, world.top_tex[bx], world.side_tex[bx])
        off = world.tex_offset[bx]
        um[ib] = np.where(fxm, Z[ib] + off[:, 1], X[ib] + off[:, 0])  # along the face
        vm[ib] = np.where(top, Z[ib] + off[:, 1], Y[ib])  # down the face (y) or z on tops
        cosi[ib] = np.abs(np.where(top, hy[ib], np.where(fxm, hx[ib], hz[ib])))
    cosi = cosi / norm[hit]
    texel = np.array([tx.texel_m for tx in world.textures])[tex]
    nlev = np.array([len(tx.levels) for tx in world.textures])[tex]
    foot = t / (f * np.maximum(cosi, 1e-3) ** COS_EXP * texel)
    lev = np.clip(np.floor(np.log2(np.maximum(foot, 1e-6)) + 0.5 + MIP_BIAS), 0, nlev - 1).astype(np.int32)
    key = tex * 16 + lev
    order = np.argsort(key, kind="stable")
    ks = key[order]
    us = (um / texel)[order]
    vs = (vm / texel)[order]
    out = np.empty((len(hit), 3), dtype=np.uint8)
    bounds = np.flatnonzero(np.diff(ks)) + 1
    starts = np.concatenate([[0], bounds])
    ends = np.concatenate([bounds, [len(ks)]])
    for a, e in zip(starts, ends):
        if e <= a:
            continue
        k = int(ks[a])
        ti, li = divmod(k, 16)
        img = world.textures[ti].levels[li]
        h_l, w_l = img.shape[:2]
        sc = 0.5 ** li
        mu = np.mod(us[a:e] * sc, w_l).astype(np.float32)
        mv = np.mod(vs[a:e] * sc, h_l).astype(np.float32)
        out[a:e] = _remap_list(img, mu, mv)
    res = np.empty_like(out)
    res[order] = out
    col = res.astype(np.float32) * np.float32(1.0 / 255.0)
    if len(ib):
        col[ib] *= world.tint[box[ib]]
        np.clip(col, 0.0, 1.0, out=col)
    albedo[hit] = col
    ncls[hit] = np.where(isg, GROUND, _LOCAL_CLASS[local])

    # sky: gradient + clouds, a function of direction only
    sky = np.flatnonzero(fl < 0)
    cloud = np.zeros(H * W, dtype=np.float32)
    if len(sky):
        e = np.clip(-dy[sky] / norm[sky], 0.0, 1.0)
        az = np.arctan2(dx[sky], dz[sky])
        cm = world.clouds
        ch, cw = cm.shape
        mu = np.mod((az / (2 * np.pi) + 0.5) * cw, cw).astype(np.float32)
        mv = (np.arcsin(e) / (np.pi / 2) * (ch - 1)).astype(np.float32)
        cd = _remap_list(cm, mu, mv)
        cd = cd * np.clip(e / 0.08, 0.0, 1.0)  # fade clouds into the horizon haze
        cloud[sky] = cd
        albedo[sky] = _sky_colour(e, cd, _SKY["clone"])
    return albedo.reshape(H, W, 3), ncls.reshape(H, W), ray_up.astype(np.float32), cloud.reshape(H, W)


# ------------------------------------------------------------------ lighting

_SKY = {  # horizon, zenith, cloud colours
    "clone": ((0.80, 0.87, 0.95), (0.30, 0.52, 0.88), (0.96, 0.96, 0.97)),
    "morning": ((0.95, 0.80, 0.62), (0.42, 0.55, 0.80), (0.98, 0.86, 0.74)),
    "overcast": ((0.76, 0.77, 0.79), (0.62, 0.64, 0.67), (0.82, 0.82, 0.83)),
    "sunset": ((1.00, 0.62, 0.30), (0.30, 0.30, 0.55), (0.95, 0.55, 0.40)),
}


def _sky_colour(e: np.ndarray, cloud: np.ndarray, pal: tuple) -> np.ndarray:
    hor, zen, cl = (np.asarray(p, dtype=np.float32) for p in pal)
    g = np.sqrt(np.clip(e, 0.0, 1.0)).astype(np.float32)[:, None]
    c = hor * (1 - g) + zen * g
    a = (0.85 * cloud).astype(np.float32)[:, None]
    return c * (1 - a) + cl * a


def _sun(az_deg: float, el_deg: float) -> np.ndarray:
    """Unit vector towards the sun: azimuth from north (+z) towards east (+x)."""
    a, e = math.radians(az_deg), math.radians(el_deg)
    return np.array([math.cos(e) * math.sin(a), -math.sin(e), math.cos(e) * math.cos(a)])


# condition: sun (azimuth, elevation), sun rgb, ambient rgb, saturation, gain
_LIGHT = {
    "clone": ((135.0, 50.0), (0.62, 0.60, 0.56), (0.46, 0.48, 0.52), 1.0, 1.0),
    "morning": ((85.0, 14.0), (0.80, 0.62, 0.44), (0.42, 0.42, 0.48), 0.9, 0.92),
    "overcast": ((150.0, 60.0), (0.12, 0.12, 0.12), (0.78, 0.79, 0.81), 0.55, 1.0),
    "sunset": ((265.0, 8.0), (0.95, 0.52, 0.28), (0.44, 0.36, 0.42), 1.0, 0.95),
}
FOG_BETA = 0.03
FOG_COLOUR = (0.78, 0.80, 0.82)


def face_factors(condition: str = "clone", sun_shift_deg: float = 0.0) -> np.ndarray:
    """(7, 3) float32 RGB lighting factor per normal class (row 0, sky, unused); the sun's
    azimuth turned by ``sun_shift_deg`` (a sun that moves, :mod:`orbsfm.synth.effects`)."""
    name = "clone" if condition == "fog" else condition
    if name not in _LIGHT:
        raise InvalidValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")
    (az, el), sun, amb, _, _ = _LIGHT[name]
    lvec = _sun(az + sun_shift_deg, el)
    lam = np.maximum(_CLASS_NORMALS @ lvec, 0.0)
    fac = np.asarray(amb)[None, :] + lam[:, None] * np.asarray(sun)[None, :]
    fac[0] = 1.0
    return fac.astype(np.float32)


def shade(r: Render, condition: str = "clone", sun_shift_deg: float = 0.0) -> np.ndarray:
    """Light a :class:`Render`: (H, W, 3) uint8 RGB (red first).

    Lambertian, one factor per face orientation (sun + ambient), so surfaces look
    the same from every viewpoint; only "fog" depends on depth:
    ``I = I exp(-beta d) + A (1 - exp(-beta d))`` with the sky = A.
    """
    if condition not in CONDITIONS:
        raise InvalidValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")
    fac = face_factors(condition, sun_shift_deg)
    img = r.albedo * fac[r.normal_class]
    sky = r.normal_class == SKY
    if condition != "fog" and condition != "clone":
        img[sky] = _sky_colour(r.ray_up[sky], r.cloud[sky], _SKY[condition])
    name = "clone" if condition == "fog" else condition
    _, _, _, sat, gain = _LIGHT[name]
    if sat != 1.0:
        lum = img @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
        img = lum[..., None] + np.float32(sat) * (img - lum[..., None])
    if gain != 1.0:
        img *= np.float32(gain)
    if condition == "fog":
        d = np.where(np.isfinite(r.depth), r.depth, np.float32(1e6))
        tr = np.exp(-np.float32(FOG_BETA) * d)[..., None]
        img = img * tr + np.asarray(FOG_COLOUR, np.float32) * (1 - tr)
    return np.clip(img * 255.0 + 0.5, 0, 255).astype(np.uint8)
