"""The synthetic city: a Manhattan grid of streets, buildings, parked vehicles, poles and bins."""

from __future__ import annotations

import math

import numpy as np

from orbsfm.synth.scene import (KIND_BIN, KIND_BUILDING, KIND_CAR, KIND_POLE, KIND_VAN, PARKING_CLEAR_M,
                                 PARKING_LANE_M, Texture, World)
from orbsfm.synth.textures import cloud_map, facade_texture, ground_texture, plain_texture, vehicle_texture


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


class _Boxes:
    """The world's boxes as parallel lists, appended one by one."""

    def __init__(self) -> None:
        self.boxes: list[tuple[float, ...]] = []
        self.kinds: list[int] = []
        self.side: list[int] = []
        self.top: list[int] = []
        self.offsets: list[tuple[float, float]] = []
        self.tints: list[tuple[float, float, float]] = []

    def add(self, box: tuple[float, ...], kind: int, side_tex: int, top_tex: int, offset: tuple[float, float],
            tint: tuple[float, float, float]) -> None:
        self.boxes.append(box)
        self.kinds.append(kind)
        self.side.append(side_tex)
        self.top.append(top_tex)
        self.offsets.append(offset)
        self.tints.append(tint)


class _Grid:
    """The street grid's dimensions, drawn from the layout generator."""

    def __init__(self, rng: np.random.Generator, extent_m: float) -> None:
        self.road_half = float(rng.uniform(6.0, 8.0))  # curb to centre line
        self.sidewalk = float(rng.uniform(3.0, 4.0))
        self.px = 2.0 * round((2 * self.road_half + rng.uniform(50.0, 70.0)) / 2.0)  # street period along x
        self.pz = 2.0 * round((2 * self.road_half + rng.uniform(50.0, 70.0)) / 2.0)
        self.lane_offset = (self.road_half - PARKING_LANE_M) / 2.0
        self.ox = float(rng.uniform(-self.px / 2, self.px / 2))
        self.oz = float(rng.uniform(-self.pz / 2, self.pz / 2))
        half = extent_m / 2.0
        self.i_range = (math.ceil((-half - self.ox) / self.px), math.floor((half - self.ox) / self.px))
        self.j_range = (math.ceil((-half - self.oz) / self.pz), math.floor((half - self.oz) / self.pz))


# texture slots: 0 ground, 1..6 facades, 7 roof, 8 car, 9 van, 10 pole, 11 paint/metal top
_WALLS = ["brick", "plaster", "brick", "stone", "panel", "brick"]
_FACADES = list(range(1, 1 + len(_WALLS)))
_ROOF, _CAR, _VAN, _POLE, _TOP = range(1 + len(_WALLS), 6 + len(_WALLS))
_PAINTS = [(1.1, 0.25, 0.2), (0.3, 0.45, 1.0), (1.15, 1.15, 1.15), (0.35, 0.35, 0.37),
           (0.85, 0.88, 0.92), (0.3, 0.6, 0.35), (1.1, 0.9, 0.4), (0.55, 0.3, 0.25)]
_BIN_TINTS = [(0.4, 0.75, 0.45), (0.6, 0.6, 0.65), (0.9, 0.6, 0.3)]


def _textures(rng: np.random.Generator, grid: _Grid) -> list[Texture]:
    """Every texture, in the slot order above."""
    tex = [ground_texture(rng, grid.px, grid.pz, grid.road_half, grid.sidewalk)]
    tex += [facade_texture(rng, wall) for wall in _WALLS]
    tex.append(plain_texture(rng, 256, 1.0 / 16, (0.42, 0.40, 0.38), 0.12, 12))
    tex.append(vehicle_texture(rng, van=False))
    tex.append(vehicle_texture(rng, van=True))
    tex.append(plain_texture(rng, 64, 1.0 / 64, (0.55, 0.56, 0.58), 0.10, 8, streaks=True))
    tex.append(plain_texture(rng, 128, 1.0 / 32, (0.78, 0.78, 0.78), 0.05, 16))
    return tex


def _lot_cuts(rng: np.random.Generator, a0: float, a1: float) -> list[float]:
    """Where a block's strip is cut into lots along its length."""
    cuts = [a0]
    while a1 - cuts[-1] > 26.0:
        cuts.append(cuts[-1] + rng.uniform(8.0, 20.0))
    if a1 - cuts[-1] > 14.0:
        cuts.append((cuts[-1] + a1) / 2.0)
    cuts.append(a1)
    return cuts


def _block_buildings(rng: np.random.Generator, out: _Boxes, x0: float, x1: float, z0: float, z1: float) -> None:
    """The buildings of one block: two rows of lots, some empty, set back from the streets."""
    along_x = rng.random() < 0.5  # strips along x (rows split in z), else transposed
    a0, a1, b0, b1 = (x0, x1, z0, z1) if along_x else (z0, z1, x0, x1)
    cuts = _lot_cuts(rng, a0, a1)
    bm = b0 + (b1 - b0) * rng.uniform(0.38, 0.62)
    for k in range(len(cuts) - 1):
        for (c0, c1) in ((b0, bm), (bm, b1)):
            if rng.random() < 0.06:
                continue  # an empty lot
            # setbacks on street sides, small gaps between neighbours
            lo_a = cuts[k] + _inset(rng, k == 0)
            hi_a = cuts[k + 1] - _inset(rng, k == len(cuts) - 2)
            lo_b = c0 + _inset(rng, c0 == b0)
            hi_b = c1 - _inset(rng, c1 == b1)
            if hi_a - lo_a < 3.0 or hi_b - lo_b < 3.0:
                continue
            h = float(rng.uniform(6.0, 30.0))
            box = (lo_a, -h, lo_b, hi_a, 0.0, hi_b) if along_x else (lo_b, -h, lo_a, hi_b, 0.0, hi_a)
            style = _FACADES[int(rng.integers(len(_FACADES)))]
            g = float(rng.uniform(0.88, 1.1))
            tint = tuple(float(g * rng.uniform(0.95, 1.05)) for _ in range(3))
            offset = (float(rng.uniform(0, 24.0)), float(rng.uniform(0, 24.0)))
            out.add(box, KIND_BUILDING, style, _ROOF, offset, (tint[0], tint[1], tint[2]))


def _parked_vehicles(rng: np.random.Generator, out: _Boxes, centre: float, sign: float, lane: float,
                     a_start: float, a_end: float, lateral_is_x: bool) -> None:
    """Vehicles parked along one curb, ``lane`` from the street's centre line on the ``sign`` side."""
    a = a_start + rng.uniform(0.0, 6.0)
    while True:
        van = rng.random() < 0.15
        ln = rng.uniform(4.8, 6.0) if van else rng.uniform(3.8, 4.8)
        wd = rng.uniform(1.9, 2.1) if van else rng.uniform(1.7, 1.9)
        ht = rng.uniform(2.0, 2.6) if van else rng.uniform(1.4, 1.6)
        if a + ln > a_end:
            return
        if rng.random() < 0.7:
            lat = centre + sign * (lane + rng.uniform(-0.1, 0.1))
            l0, l1 = lat - wd / 2, lat + wd / 2
            if lateral_is_x:
                box, offset = (l0, -ht, a, l1, 0.0, a + ln), (-l0, -a)
            else:
                box, offset = (a, -ht, l0, a + ln, 0.0, l1), (-a, -l0)
            paint = _PAINTS[int(rng.integers(len(_PAINTS)))] if not van else (1.15, 1.15, 1.12)
            out.add(box, KIND_VAN if van else KIND_CAR, _VAN if van else _CAR, _TOP, offset, paint)
        a += ln + rng.uniform(0.8, 3.0) + (rng.uniform(3.0, 12.0) if rng.random() < 0.3 else 0.0)


def _sidewalk_objects(rng: np.random.Generator, out: _Boxes, centre: float, sign: float, curb: float,
                      a_start: float, a_end: float, lateral_is_x: bool) -> None:
    """Poles and bins along one sidewalk (``curb``: its distance from the street's centre line)."""
    a = a_start - PARKING_CLEAR_M + 5.0 + rng.uniform(0, 8.0)
    while a < a_end + PARKING_CLEAR_M - 5.0:
        if rng.random() < 0.75:
            s = rng.uniform(0.16, 0.26)
            lat = centre + sign * (curb + 0.6 + s / 2)
            hgt = rng.uniform(3.0, 6.5)
            box = _ground_box(lat, a, s, s, hgt, lateral_is_x)
            g = rng.uniform(0.7, 1.1)
            offset = (rng.uniform(0, 1), rng.uniform(0, 1))
            out.add(box, KIND_POLE, _POLE, _TOP, offset, (g, g, g * 1.02))
        else:
            s, d = rng.uniform(0.5, 0.9), rng.uniform(0.5, 0.8)
            lat = centre + sign * (curb + 1.0 + d / 2)
            hgt = rng.uniform(0.9, 1.4)
            box = _ground_box(lat, a, d, s, hgt, lateral_is_x)
            out.add(box, KIND_BIN, _POLE, _TOP, (0.0, 0.0), _BIN_TINTS[int(rng.integers(3))])
        a += rng.uniform(10.0, 22.0)


def _street_objects(rng: np.random.Generator, out: _Boxes, grid: _Grid, centre: float, a_start: float,
                    a_end: float, lateral_is_x: bool) -> None:
    """Parked vehicles, then poles and bins, on both sides of one street segment."""
    for sign in (-1.0, 1.0):
        _parked_vehicles(rng, out, centre, sign, grid.road_half - 1.1, a_start, a_end, lateral_is_x)
        _sidewalk_objects(rng, out, centre, sign, grid.road_half, a_start, a_end, lateral_is_x)


def make_world(seed: int, extent_m: float = 600.0) -> World:
    """Build the deterministic world for ``seed`` covering about ``extent_m`` square
    (centred on the origin). Takes ~1 s (mostly the ground texture)."""
    ss = np.random.SeedSequence([int(seed), 0x5EED5])
    r_layout, r_tex = (np.random.default_rng(s) for s in ss.spawn(2))
    grid = _Grid(r_layout, extent_m)
    tex = _textures(r_tex, grid)
    clouds = cloud_map(r_tex)
    (i_lo, i_hi), (j_lo, j_hi) = grid.i_range, grid.j_range
    out = _Boxes()
    inset = grid.road_half + grid.sidewalk
    for i in range(i_lo, i_hi):
        for j in range(j_lo, j_hi):
            _block_buildings(r_layout, out, grid.ox + i * grid.px + inset, grid.ox + (i + 1) * grid.px - inset,
                             grid.oz + j * grid.pz + inset, grid.oz + (j + 1) * grid.pz - inset)
    clear = grid.road_half + PARKING_CLEAR_M
    for i in range(i_lo, i_hi + 1):  # north-south streets
        for j in range(j_lo, j_hi):
            _street_objects(r_layout, out, grid, grid.ox + i * grid.px, grid.oz + j * grid.pz + clear,
                            grid.oz + (j + 1) * grid.pz - clear, True)
    for j in range(j_lo, j_hi + 1):  # east-west streets
        for i in range(i_lo, i_hi):
            _street_objects(r_layout, out, grid, grid.oz + j * grid.pz, grid.ox + i * grid.px + clear,
                            grid.ox + (i + 1) * grid.px - clear, False)
    return World(
        seed=int(seed), extent_m=float(extent_m), period_x=grid.px, period_z=grid.pz, origin_x=grid.ox,
        origin_z=grid.oz, road_half_width=grid.road_half, sidewalk_width=grid.sidewalk,
        lane_offset=grid.lane_offset, street_i=(i_lo, i_hi), street_j=(j_lo, j_hi),
        boxes=np.asarray(out.boxes, dtype=np.float64).reshape(-1, 6),
        kind=np.asarray(out.kinds, dtype=np.int8), side_tex=np.asarray(out.side, dtype=np.int16),
        top_tex=np.asarray(out.top, dtype=np.int16), tex_offset=np.asarray(out.offsets, dtype=np.float64).reshape(-1, 2),
        tint=np.asarray(out.tints, dtype=np.float32).reshape(-1, 3), textures=tuple(tex), ground_tex=0,
        clouds=clouds,
    )
