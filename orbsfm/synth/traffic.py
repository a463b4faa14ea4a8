"""Other vehicles that drive: boxes that move in straight lines, and the pixels they cover.

A route's ``count`` vehicles (``synthetic.effects.traffic``) are drawn from four
kinds in turn, each up to :data:`ATTEMPTS` times until one is safe:

- ``oncoming``: in the opposite lane of the ego's first street, driving towards it;
- ``crossing``: on the cross street of the first intersection ahead, through it;
- ``leaving``: a car parked ahead on the ego's side that pulls away along the curb;
- ``lead``: ahead in the ego's own lane, faster than the ego ever drives.

Each moves along a street axis at constant speed from its start time (a parked car
stands until then), so every mover stays an axis-aligned box the renderer draws
as it draws the static world, its texture carried with it. A candidate whose box
would ever touch the ego vehicle's footprint is dropped. The dynamic mask of a
frame is exactly the pixels where a mover is the nearest surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from orbsfm.synth.scene import KIND_CAR, KIND_VAN, Trajectory, World

KINDS = ("oncoming", "crossing", "leaving", "lead")
EGO_HALF = (1.0, 2.4)  # the ego vehicle's footprint, half width and half length (m)
ATTEMPTS = 12  # draws per vehicle before its slot stays empty


@dataclass(frozen=True)
class Traffic:
    """The movers of one route: rows of ``world.boxes`` and how they move.

    Attributes:
        indices: (K,) int rows of the world's boxes that move.
        start_boxes: (K, 6) their boxes at time 0 (and until their start).
        start_offsets: (K, 2) their texture offsets at time 0.
        velocity: (K, 2) m/s along world (x, z).
        start: (K,) s: when each starts moving.
        kinds: the kind of each (:data:`KINDS`).
    """

    indices: np.ndarray
    start_boxes: np.ndarray
    start_offsets: np.ndarray
    velocity: np.ndarray
    start: np.ndarray
    kinds: tuple[str, ...]

    def displacement(self, t: float) -> np.ndarray:
        """(K, 2) how far each mover has driven along (x, z) at time ``t``."""
        return self.velocity * np.maximum(t - self.start, 0.0)[:, None]

    def world_at(self, world: World, t: float) -> World:
        """``world`` with every mover where it is at time ``t`` (a shallow copy)."""
        if len(self.indices) == 0:
            return world
        d = self.displacement(t)
        boxes = world.boxes.copy()
        offs = world.tex_offset.copy()
        boxes[self.indices] = self.start_boxes + np.stack([d[:, 0], 0 * d[:, 0], d[:, 1]] * 2, axis=1)
        offs[self.indices] = self.start_offsets - d
        return replace(world, boxes=boxes, tex_offset=offs)


def _box_along(centre_xz: np.ndarray, along_x: bool, length: float, width: float, height: float) -> np.ndarray:
    (x, z), hl, hw = centre_xz, length / 2, width / 2
    if along_x:
        return np.array([x - hl, -height, z - hw, x + hl, 0.0, z + hw])
    return np.array([x - hw, -height, z - hl, x + hw, 0.0, z + hl])


def _touches_ego(box0: np.ndarray, velocity: np.ndarray, start: float, traj: Trajectory, margin: float = 0.5
                 ) -> bool:
    """Whether a mover ever overlaps the ego's footprint (9 points of it, grown by ``margin``)."""
    d = velocity[None, :] * np.maximum(traj.times - start, 0.0)[:, None]
    lo = np.stack([box0[0] + d[:, 0], box0[2] + d[:, 1]], axis=1) - margin
    hi = np.stack([box0[3] + d[:, 0], box0[5] + d[:, 1]], axis=1) + margin
    fwd = np.stack([np.sin(traj.yaw), np.cos(traj.yaw)], axis=1)
    right = np.stack([np.cos(traj.yaw), -np.sin(traj.yaw)], axis=1)
    for a in (-1.0, 0.0, 1.0):
        for b in (-1.0, 0.0, 1.0):
            q = traj.position + a * EGO_HALF[1] * fwd + b * EGO_HALF[0] * right
            if np.any(np.all((q >= lo) & (q <= hi), axis=1)):
                return True
    return False


def _next_intersection(world: World, start: np.ndarray, fwd: np.ndarray, along_x: bool) -> np.ndarray:
    """(x, z) of the first intersection ahead of ``start`` (on a street centre line) along ``fwd``."""
    k = 0 if along_x else 1
    origin, period = (world.origin_x, world.period_x) if along_x else (world.origin_z, world.period_z)
    sign = float(np.sign(fwd[k]))
    n = (start[k] - origin) / period
    n = math.floor(n) + 1 if sign > 0 else math.ceil(n) - 1
    node = start.copy()
    node[k] = origin + n * period
    if (node[k] - start[k]) * sign < world.road_half_width:  # already in it: the next one
        node[k] += sign * period
    return node


def make_traffic(world: World, traj: Trajectory, seed: int, count: int) -> tuple[World, Traffic]:
    """``count`` movers for the route ``traj`` (fewer where no safe place is found): the world
    with their boxes appended, and their motion. Deterministic in (world, route, seed, count)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x7AFF1C]))
    cars = np.flatnonzero(np.isin(world.kind, (KIND_CAR, KIND_VAN)))
    p0, yaw0 = traj.position[0], float(traj.yaw[0])
    fwd = np.array([math.sin(yaw0), math.cos(yaw0)])
    fwd = np.round(fwd)  # the streets run north-south or east-west
    right = np.array([fwd[1], -fwd[0]])
    along_x = abs(fwd[0]) > 0.5
    centre_line = p0 - world.lane_offset * right  # the street's centre line through the start
    v_max = float(np.max(traj.speed)) if len(traj.speed) else 0.0
    new_boxes, new_src, velocities, starts, kinds, moved_rows = [], [], [], [], [], []
    attempts = [KINDS[slot % len(KINDS)] for slot in range(count) for _ in range(ATTEMPTS)]
    placed_slot = -1
    for n_try, kind in enumerate(attempts):
        slot = n_try // ATTEMPTS
        if slot == placed_slot:
            continue  # this slot has its vehicle
        length, width, height = rng.uniform(3.8, 4.8), rng.uniform(1.7, 1.9), rng.uniform(1.4, 1.6)
        row = None
        if kind == "oncoming":
            at = centre_line - world.lane_offset * right + fwd * rng.uniform(25.0, 70.0)
            box, vel, t0 = _box_along(at, along_x, length, width, height), -fwd * rng.uniform(5.0, 10.0), 0.0
        elif kind == "lead":
            at = p0 + fwd * rng.uniform(10.0, 25.0)
            box, vel, t0 = _box_along(at, along_x, length, width, height), fwd * (v_max + rng.uniform(1.0, 3.0)), 0.0
        elif kind == "crossing":
            node = _next_intersection(world, centre_line, fwd, along_x)
            cross = np.array([fwd[1], -fwd[0]]) * rng.choice([-1.0, 1.0])
            lane = node + world.lane_offset * np.array([cross[1], -cross[0]])  # traffic keeps right
            v = rng.uniform(6.0, 10.0)
            t_pass = rng.uniform(0.0, traj.times[-1] + 1.0)
            at = lane - cross * v * t_pass
            box, vel, t0 = _box_along(at, not along_x, length, width, height), cross * v, 0.0
        else:  # leaving: a parked car ahead on the ego's side pulls away along the curb
            rel = (0.5 * (world.boxes[cars][:, [0, 2]] + world.boxes[cars][:, [3, 5]]) - p0)
            ahead, side = rel @ fwd, rel @ right
            ok = cars[(ahead > 8.0) & (ahead < 45.0) & (side > 0.0) & (side < world.road_half_width + 1.0)]
            ok = np.setdiff1d(ok, moved_rows)
            if len(ok) == 0:
                continue
            row = int(rng.choice(ok))
            box, vel, t0 = world.boxes[row].copy(), fwd * rng.uniform(3.0, 6.0), float(rng.uniform(0.3, 2.5))
        if _touches_ego(box, vel, t0, traj):
            continue
        placed_slot = slot
        kinds.append(kind)
        velocities.append(vel)
        starts.append(t0)
        if row is None:
            new_boxes.append(box)
            new_src.append(int(rng.choice(cars)) if len(cars) else -1)
            moved_rows.append(-1)
        else:
            moved_rows.append(row)
    m = len(world.boxes)
    idx, new_rows = [], iter(range(m, m + len(new_boxes)))
    for r in moved_rows:
        idx.append(r if r >= 0 else next(new_rows))
    if new_boxes:
        src = np.array([s if s >= 0 else 0 for s in new_src])
        nb = np.array(new_boxes)
        offsets = np.stack([-nb[:, 0], -nb[:, 2]], axis=1)  # the texture starts at the box's corner
        world = replace(
            world, boxes=np.concatenate([world.boxes, nb]), kind=np.concatenate([world.kind, world.kind[src]]),
            side_tex=np.concatenate([world.side_tex, world.side_tex[src]]),
            top_tex=np.concatenate([world.top_tex, world.top_tex[src]]),
            tex_offset=np.concatenate([world.tex_offset, offsets]),
            tint=np.concatenate([world.tint, world.tint[src]]))
    idx_a = np.array(idx, dtype=np.int64)
    traffic = Traffic(indices=idx_a, start_boxes=world.boxes[idx_a].copy(), start_offsets=world.tex_offset[idx_a].copy(),
                      velocity=np.array(velocities).reshape(-1, 2), start=np.array(starts, dtype=np.float64),
                      kinds=tuple(kinds))
    return world, traffic


def dynamic_mask(box_ids: np.ndarray, traffic: Traffic | None) -> np.ndarray:
    """(H, W) bool: pixels whose nearest surface is a mover (``box_ids``: the render's box per pixel)."""
    if traffic is None or len(traffic.indices) == 0:
        return np.zeros(box_ids.shape, dtype=bool)
    return np.isin(box_ids, traffic.indices)
