"""Procedural textures of the synthetic world: ground with road markings, facades, vehicles, sky.

Each is a mip pyramid (:class:`orbsfm.synth.scene.Texture`) drawn from its own random generator.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from orbsfm.synth.scene import CROSSWALK_M, FACADE_TEXEL_M, GROUND_TEXEL_M, PARKING_LANE_M, STOP_LINE_M, Texture

_STOREY_M = 3.2
_FACADE_TILE = (512, 960)  # texels (rows = 4 storeys, cols = 24 m)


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


_M_ASPH, _M_WALK, _M_INNER, _M_PAINT = 0, 1, 2, 3  # ground materials
_GROUND_TINTS = np.array([[0.98, 1.0, 1.04], [1.0, 0.98, 0.95], [1.0, 0.95, 0.8], [1.0, 1.0, 0.97]], np.float32)


class _GroundGrid:
    """Texel coordinates of one grid period of ground, relative to an intersection centre."""

    def __init__(self, px: float, pz: float, road_half: float) -> None:
        self.t = t = GROUND_TEXEL_M
        self.px, self.pz = px, pz
        self.nx, self.nz = int(round(px / t)), int(round(pz / t))
        xa = np.arange(self.nx, dtype=np.float32) * t
        za = np.arange(self.nz, dtype=np.float32) * t
        self.sx = np.where(xa < px / 2, xa, xa - px).astype(np.float32)  # signed offset from N-S centre
        self.sz = np.where(za < pz / 2, za, za - pz).astype(np.float32)
        self.ax, self.az = np.abs(self.sx), np.abs(self.sz)
        self.road_half = road_half
        self.curb = np.float32(road_half)  # road half width, as the texel coordinates' float32
        self.road = (self.ax <= self.curb)[None, :] | (self.az <= self.curb)[:, None]
        self.beyond = np.minimum(self.ax[None, :], self.az[:, None]) - self.curb  # distance past the nearer curb


def _asphalt(rng: np.random.Generator, g: _GroundGrid) -> np.ndarray:
    """(nz, nx) luminance of asphalt: noise, gravel grain and speckle, stains, sealed cracks, patches."""
    nz, nx, t, px, pz = g.nz, g.nx, g.t, g.px, g.pz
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
    road_half = g.road_half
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
    return lum


def _sidewalks(rng: np.random.Generator, g: _GroundGrid, lum: np.ndarray, sidewalk: float) -> np.ndarray:
    """Sidewalk slabs (0.75 m) with dark joints, curb band, gutter line and the block interior,
    drawn into ``lum``; returns the (nz, nx) material map."""
    nz, nx, t, sx, sz, road, beyond = g.nz, g.nx, g.t, g.sx, g.sz, g.road, g.beyond
    mat = np.zeros((nz, nx), np.uint8)
    side_mask = (~road) & (beyond <= sidewalk)
    mat[side_mask] = _M_WALK
    mat[(~road) & ~side_mask] = _M_INNER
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
    np.copyto(lum, 0.24 + 0.05 * _noise(rng, nz, nx, 8), where=mat == _M_INNER)
    return mat


def _road_paint(g: _GroundGrid) -> np.ndarray:
    """(nz, nx) bool: centre and edge lines, zebra crossings, stop lines."""
    sx, sz, ax, az, curb = g.sx, g.sz, g.ax, g.az, g.curb
    paint = np.zeros((g.nz, g.nx), dtype=bool)
    lane = curb - PARKING_LANE_M
    for lateral_is_x in (True, False):
        # street along z (lateral x) or along x (lateral z); a = lateral, b = along
        sa, aa, sb, ab, pb = (sx, ax, sz, az, g.pz) if lateral_is_x else (sz, az, sx, ax, g.px)

        def outer(ma: np.ndarray, mb: np.ndarray) -> np.ndarray:
            return (mb[:, None] & ma[None, :]) if lateral_is_x else (ma[:, None] & mb[None, :])

        dash = ((pb / 2 - ab) % 6.0) < 3.0
        paint |= outer(aa <= 0.075, dash & (ab > curb + 5.0))  # dashed centre line
        paint |= outer(np.abs(aa - lane) <= 0.06, ab > curb + STOP_LINE_M[1] + 0.2)  # solid edge lines
        zebra = (ab >= curb + CROSSWALK_M[0]) & (ab <= curb + CROSSWALK_M[1])
        paint |= outer((aa <= curb - 0.3) & ((sa % 1.0) < 0.5), zebra)
        # stop lines across the right-hand lane of traffic approaching the intersection:
        # northbound (+z) keeps to +x and approaches from -z; eastbound (+x) keeps to -z
        # and approaches from -x; southbound / westbound mirror these.
        sgn = 1.0 if lateral_is_x else -1.0
        near_side = (sb <= -(curb + STOP_LINE_M[0])) & (sb >= -(curb + STOP_LINE_M[1]))
        far_side = (sb >= curb + STOP_LINE_M[0]) & (sb <= curb + STOP_LINE_M[1])
        paint |= outer((sgn * sa >= 0.15) & (sgn * sa <= lane), near_side)
        paint |= outer((-sgn * sa >= 0.15) & (-sgn * sa <= lane), far_side)
    return paint


def _manholes(rng: np.random.Generator, g: _GroundGrid, lum: np.ndarray, mat: np.ndarray) -> None:
    """A few manhole covers on the roads, drawn into ``lum`` and ``mat``."""
    nz, nx, t, px, pz, curb = g.nz, g.nx, g.t, g.px, g.pz, g.curb
    for _ in range(int(rng.integers(4, 8))):
        along = rng.uniform(curb + 6.0, min(px, pz) / 2 - 1.5) * rng.choice([-1.0, 1.0])
        lat = rng.uniform(-curb + 1.0, curb - 1.0)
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
            mat[r0 - k : r0 + k + 1, c0 - k : c0 + k + 1][rr < rad + 0.05] = _M_ASPH


def ground_texture(rng: np.random.Generator, px: float, pz: float, road_half: float,
                   sidewalk: float) -> Texture:
    """One grid period of ground, tile origin at an intersection centre.

    Rows follow z, columns follow x: texel (r, c) is at ``(x, z) = (c, r) * texel``
    relative to the intersection of street i = 0 and street j = 0. Built as one
    luminance channel plus a material map, coloured at the end.
    """
    g = _GroundGrid(px, pz, road_half)
    lum = _asphalt(rng, g)
    mat = _sidewalks(rng, g, lum, sidewalk)
    paint = _road_paint(g)
    np.copyto(lum, 0.80 + 0.06 * _noise(rng, g.nz, g.nx, 4), where=paint)
    mat[paint] = _M_PAINT
    del paint
    _manholes(rng, g, lum, mat)
    lum *= 1.0 + 0.05 * _noise(rng, g.nz, g.nx, 320)
    lum *= 255.0
    chans = [cv2.multiply(lum, _GROUND_TINTS[:, c][mat]) for c in range(3)]
    u8 = cv2.merge([np.clip(ch + 0.5, 0, 255).astype(np.uint8) for ch in chans])
    return Texture(levels=_pyramid(u8), texel_m=float(g.t))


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


def facade_texture(rng: np.random.Generator, wall: str) -> Texture:
    """A 24 m x 12.8 m facade tile (4 storeys of 3.2 m, 6-10 window bays)."""
    # One function on purpose: one drawing pass over a single tile (walls, bays, windows,
    # frames), each step painting into the same arrays in the random generator's order.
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


def vehicle_texture(rng: np.random.Generator, van: bool) -> Texture:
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


def plain_texture(rng: np.random.Generator, size: int, texel_m: float, base: tuple[float, float, float],
                   amp: float, cell: float, streaks: bool = False) -> Texture:
    """Square tiling texture: base colour modulated by two noise octaves."""
    n = amp * _noise(rng, size, size, cell) + 0.6 * amp * _noise(rng, size, size, 2)
    if streaks:  # vertical streaks (constant down the rows)
        s = _noise(rng, 8, size, 2)
        n = n + 0.06 * np.repeat(s[:1], size, axis=0)
    img = np.asarray(base, np.float32)[None, None, :] * (1.0 + n)[:, :, None]
    return _to_texture(np.clip(img, 0, 1), texel_m)


def repetitive_texture(size: int, texel_m: float, period: int, base: tuple[float, float, float],
                       contrast: float = 0.35) -> Texture:
    """Square tiling texture of identical tiles, ``period`` texels a side, with no noise: a
    bright square window in a dark frame repeated exactly, so that every tile looks like its
    neighbours (the repetitive facades on which feature matching aliases)."""
    if size % period:
        raise ValueError(f"size {size} must be a multiple of the period {period}")
    y, x = np.mgrid[0:size, 0:size] % period
    inner = (x >= period // 4) & (x < period - period // 4) & (y >= period // 4) & (y < period - period // 4)
    n = np.where(inner, contrast, -contrast).astype(np.float32)
    img = np.asarray(base, np.float32)[None, None, :] * (1.0 + n)[:, :, None]
    return _to_texture(np.clip(img, 0, 1), texel_m)


def cloud_map(rng: np.random.Generator) -> np.ndarray:
    """(128, 512) float32 soft cloud density in [0, 1], periodic in azimuth."""
    h, w = 128, 512
    n = 0.6 * _noise(rng, h, w, 48) + 0.3 * _noise(rng, h, w, 16) + 0.15 * _noise(rng, h, w, 6)
    d = np.clip((n - 0.1) / 1.1, 0.0, 1.0)
    return (d * d * (3 - 2 * d)).astype(np.float32)


# ---------------------------------------------------------------------- world
