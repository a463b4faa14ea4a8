"""Grades: a ground that rises and falls, so that a drive climbs and the camera pitches with it.

The ground is the height field ``y = -h(x, z)`` (world y points down) with

    h(x, z) = sum_i a_i sin(k_i . (x, z) + phi_i),

plane waves of random direction and wavelength (60-120 m), one main, the others smaller,, scaled so that no
slope exceeds ``grade`` (``a_i |k_i|`` sums to it) and no height exceeds
:data:`MAX_HEIGHT_M`. The boxes of the world keep their footprint and height above
the ground: :meth:`Terrain.seat` lifts each to the ground under its centre and
sinks its base below the lowest ground, so that no box floats on a slope (the
part under the ground is hidden by the ground in front of it). The vehicle rides
the surface: :func:`grade_motion` gives its pitch and roll from the slope under
it and its height from the ground, in :func:`orbsfm.synth.effects.body_transforms`'
form, so that every layout's ground truth carries them.

Written by hand: the renderer casts rays analytically (no mesh), and no library
intersects a ray with a sum of sines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orbsfm.errors import InvalidValueError

MAX_HEIGHT_M = 3.0
"""Largest ground height above or below y = 0."""
WAVELENGTH_M = (60.0, 120.0)
MARCH_M = 5.0
"""Longest step across the ground of the march along a ray (a twelfth of the shortest wave)."""
MAX_RANGE_M = 250.0
"""No ground hit beyond this distance across the ground (the sky is drawn there; boxes end at 200 m)."""
BISECTIONS = 10
"""Halvings of the march step that holds a hit (5 m / 1024 across the ground), then one false-position step."""


@dataclass(frozen=True)
class Terrain:
    """The ground height field (see the module docstring).

    Attributes:
        amplitude: (n,) metres.
        wave: (n, 2) wave vectors in world (x, z), radians a metre.
        phase: (n,) radians.
    """

    amplitude: np.ndarray
    wave: np.ndarray
    phase: np.ndarray

    @property
    def max_height(self) -> float:
        """Bound on |h| (metres)."""
        return float(np.sum(np.abs(self.amplitude)))

    @property
    def max_slope(self) -> float:
        """Bound on |grad h|."""
        return float(np.sum(np.abs(self.amplitude) * np.linalg.norm(self.wave, axis=1)))

    def _arg(self, x: np.ndarray, z: np.ndarray) -> list[np.ndarray]:
        return [self.wave[i, 0] * x + self.wave[i, 1] * z + self.phase[i] for i in range(len(self.amplitude))]

    def height(self, x, z) -> np.ndarray:
        """Ground height h (metres, up) at world (x, z), any matching shapes."""
        x, z = np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64)
        return sum(a * np.sin(arg) for a, arg in zip(self.amplitude, self._arg(x, z)))

    def gradient(self, x, z) -> tuple[np.ndarray, np.ndarray]:
        """(dh/dx, dh/dz) at world (x, z)."""
        x, z = np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64)
        gx, gz = np.zeros(np.broadcast(x, z).shape), np.zeros(np.broadcast(x, z).shape)
        for i, arg in enumerate(self._arg(x, z)):
            c = self.amplitude[i] * np.cos(arg)
            gx = gx + c * self.wave[i, 0]
            gz = gz + c * self.wave[i, 1]
        return gx, gz

    def seat(self, boxes: np.ndarray) -> np.ndarray:
        """(M, 6) world boxes of ``boxes`` (M, 6) given on a flat ground (ymax = 0, ymin =
        -height): each lifted by the ground height under its centre, its base sunk to
        ``max_height`` below y = 0."""
        b = np.array(boxes, dtype=np.float64, copy=True)
        if len(b) == 0:
            return b
        h = self.height(0.5 * (b[:, 0] + b[:, 3]), 0.5 * (b[:, 2] + b[:, 5]))
        b[:, 1] -= h
        b[:, 4] = np.maximum(b[:, 4] - h, self.max_height + 0.01)
        return b

    def intersect(self, cam: np.ndarray, D: list[np.ndarray], t_max: np.ndarray | None = None) -> np.ndarray:
        """Ray parameter t of each ray's first ground hit, ``inf`` where it has none.

        Every ground point lies in the band ``|y| <= max_height``; each ray is
        marched through its part of the band (up to :data:`MAX_RANGE_M` away) in
        steps of :data:`MARCH_M` across the ground, or longer where its height above the
        ground shows that no slope can reach it sooner, and the first step
        that ends below the ground is bisected, then the hit is interpolated in its last bracket.

        Args:
            cam: (3,) camera centre in the world, above the ground under it.
            D: world ray directions, three (H, W) arrays (camera z = 1, so t is the z-depth).
            t_max: (H, W), optional: no hit is looked for beyond it (the depth of a box the
                ray hits first), so that those rays are marched only up to the box.

        Returns:
            (H, W) float32.
        """
        A = self.max_height
        dx, dy, dz = (d.astype(np.float64).ravel() for d in D)
        out = np.full(dx.shape, np.inf)
        flat = np.hypot(dx, dz)
        with np.errstate(divide="ignore", invalid="ignore"):
            enter = np.where(dy > 0, (-A - cam[1]) / dy, np.where(dy < 0, (A - cam[1]) / dy, -np.inf))
            leave = np.where(dy > 0, (A - cam[1]) / dy, np.where(dy < 0, (-A - cam[1]) / dy, np.inf))
        inside = abs(cam[1]) <= A
        t_lo = np.maximum(np.where(inside, 0.0, enter), 0.0)
        t_hi = np.minimum(leave, MAX_RANGE_M / np.maximum(flat, 1e-9))
        if t_max is not None:
            t_hi = np.minimum(t_hi, t_max.astype(np.float64).ravel())
        if not inside:  # from above the band only rays that point down reach it
            t_hi = np.where(dy > 0, t_hi, -np.inf)
        todo = np.flatnonzero(t_hi > t_lo)
        step = MARCH_M / np.maximum(flat[todo], 1e-9)

        def under(idx: np.ndarray, t: np.ndarray) -> np.ndarray:  # >= 0: the point at t is under the ground
            return cam[1] + t * dy[idx] + self.height(cam[0] + t * dx[idx], cam[2] + t * dz[idx])

        # the ground can rise towards a ray by at most max_slope across the ground: a ray at a gap g
        # above it cannot meet it within g / (dy + max_slope * flat), a longer step where it is high
        closing = dy + self.max_slope * flat
        idx, prev = todo, t_lo[todo]
        found_idx, found_lo, found_hi = [], [], []
        while len(idx):
            t = np.minimum(prev + step, t_hi[idx])
            f = under(idx, t)
            hit = f >= 0
            found_idx.append(idx[hit])
            found_lo.append(prev[hit])
            found_hi.append(t[hit])
            go = ~hit & (t < t_hi[idx]) & (closing[idx] > 0)  # a ray that climbs faster than any slope is free
            idx, prev, f = idx[go], t[go], f[go]
            step = np.maximum(MARCH_M / np.maximum(flat[idx], 1e-9), -f / closing[idx])
        idx = np.concatenate(found_idx) if found_idx else np.empty(0, dtype=np.int64)
        lo = np.concatenate(found_lo) if found_lo else np.empty(0)
        hi = np.concatenate(found_hi) if found_hi else np.empty(0)
        f_lo, f_hi = under(idx, lo), under(idx, hi)
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            f_mid = under(idx, mid)
            sink = f_mid >= 0
            hi, f_hi = np.where(sink, mid, hi), np.where(sink, f_mid, f_hi)
            lo, f_lo = np.where(sink, lo, mid), np.where(sink, f_lo, f_mid)
        # one false-position step in the last bracket (a few mm across, where the ground is a plane
        # to 1e-8 m): the crossing of the line through its two ends
        w = np.divide(-f_lo, f_hi - f_lo, out=np.full_like(lo, 0.5), where=f_hi > f_lo)
        out[idx] = lo + np.clip(w, 0.0, 1.0) * (hi - lo)
        return out.reshape(D[0].shape).astype(np.float32)


def make_terrain(seed: int, grade: float, waves: int = 2) -> Terrain | None:
    """The height field of a world seed with slopes up to ``grade`` (rise over run); None at 0."""
    if grade <= 0:
        return None
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x67AD3]))
    lam = rng.uniform(*WAVELENGTH_M, waves)
    theta = rng.uniform(0.0, 2 * math.pi, waves)
    k = (2 * math.pi / lam)[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    share = np.array([1.0, *rng.uniform(0.2, 0.4, waves - 1)])  # one main wave, the others smaller
    a = grade * share / share.sum() / np.linalg.norm(k, axis=1)  # sum a_i |k_i| = grade
    if a.sum() > MAX_HEIGHT_M:
        a *= MAX_HEIGHT_M / a.sum()
    return Terrain(amplitude=a, wave=k, phase=rng.uniform(0.0, 2 * math.pi, waves))


CLIMB_WAVELENGTH_M = 100.0
"""The wave a bump-and-grade route climbs: level at its start, its slope steepest 25 m on."""
CLIMB_SHARE = 0.75
"""Share of ``grade`` that wave takes; the world seed's own terrain, at the rest, makes the bumps."""


def climbing_terrain(seed: int, grade: float, start: np.ndarray, heading: float) -> Terrain | None:
    """A bump-and-grade route's ground (None at 0): one long wave along the route's first
    heading (``heading`` radians, world (x, z) direction (sin, cos), as a route's yaw) with its
    trough under ``start`` (world (x, z)), so that the vehicle starts level and climbs
    (2 x 0.75 x 0.04 x 100 / 2 pi = 0.95 m over the wave's first half at ``grade`` 0.04: a
    climb a first camera's frame sees, where the seed's rolling ground, level on average,
    climbs a few tenths of a metre), plus :func:`make_terrain`'s ground at a quarter of the
    slope as the bumps. Slopes stay within ``grade``."""
    base = make_terrain(seed, grade)
    if base is None:
        return None
    k = 2 * math.pi / CLIMB_WAVELENGTH_M
    along = np.array([math.sin(heading), math.cos(heading)])
    phase = -k * float(along @ np.asarray(start, dtype=np.float64)) - math.pi / 2  # the trough at the start
    return Terrain(amplitude=np.r_[CLIMB_SHARE * grade / k, (1 - CLIMB_SHARE) * base.amplitude],
                   wave=np.vstack([k * along[None], base.wave]), phase=np.r_[phase, base.phase])


def grade_motion(terrain: Terrain | None, position: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, 3) pitch (rad, + = nose down), roll (rad, + = right side down) and heave (m, up) of a
    vehicle on the terrain at ground positions (N, 2) world (x, z) with headings ``yaw`` (N,):
    the slope under it along and across its heading, and the ground height. Zeros without one."""
    position = np.asarray(position, dtype=np.float64).reshape(-1, 2)
    out = np.zeros((len(position), 3))
    if terrain is None or len(position) == 0:
        return out
    x, z = position[:, 0], position[:, 1]
    gx, gz = terrain.gradient(x, z)
    yaw = np.asarray(yaw, dtype=np.float64)
    along = gx * np.sin(yaw) + gz * np.cos(yaw)  # rise along the heading (sin yaw, cos yaw)
    across = gx * np.cos(yaw) - gz * np.sin(yaw)  # rise towards the right (cos yaw, -sin yaw)
    out[:, 0] = -np.arctan(along)  # uphill: nose up
    out[:, 1] = -np.arctan(across)  # ground rising to the right: right side up
    out[:, 2] = terrain.height(x, z)
    return out
