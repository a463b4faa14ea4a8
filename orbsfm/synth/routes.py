"""Vehicle routes through the synthetic city: lane-keeping paths with turns, speed profiles and stops."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orbsfm.errors import InvalidValueError
from orbsfm.synth.scene import STOP_SETBACK_M, Trajectory, World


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


@dataclass
class _Plan:
    """A route being laid out node by node: its segments and the speed constraints along it."""

    segs: list[_Seg] = field(default_factory=list)
    s_cur: float = 0.0  # arc length laid so far
    stop_s: list[float] = field(default_factory=list)  # where the vehicle halts
    cruise: list[tuple[float, float]] = field(default_factory=list)  # (s_from, cruise speed) breakpoints
    turn_limits: list[tuple[float, float, float]] = field(default_factory=list)  # (s_from, s_to, v_max)

    def pick_cruise(self, rng: np.random.Generator, s_from: float) -> None:
        v = rng.uniform(6.0, 12.0) if rng.random() < 0.85 else rng.uniform(3.5, 6.0)
        self.cruise.append((s_from, float(v)))


def _start(rng: np.random.Generator, inside, i_range: tuple[int, int], j_range: tuple[int, int]
           ) -> tuple[int, int, int]:
    """The first node (i, j) and heading index: one whose previous node is also inside."""
    while True:
        ni, nj = int(rng.integers(i_range[0], i_range[1] + 1)), int(rng.integers(j_range[0], j_range[1] + 1))
        h = int(rng.integers(4))
        if inside(ni - int(_DIRS[h][0]), nj - int(_DIRS[h][1])):
            return ni, nj, h


def _plan_route(world: World, rng: np.random.Generator, n_frames: int, with_stops: bool, need_len: float
                ) -> _Plan:
    """Lay out the path: straights and turns from node to node until it is ``need_len`` long."""
    # One function on purpose: the node loop carries position, heading and the plan from
    # one intersection to the next; the random draws must stay in this order.
    road_half, lane = world.road_half_width, world.lane_offset
    r_right, r_left = road_half - lane + 3.0, road_half + lane - 1.0
    curve_r, curve_l = _turn_curve(r_right, 4.0), _turn_curve(r_left, 4.0)
    i_range = (world.street_i[0] + 1, world.street_i[1] - 1)
    j_range = (world.street_j[0] + 1, world.street_j[1] - 1)
    if i_range[1] - i_range[0] < 1 or j_range[1] - j_range[0] < 1:
        raise InvalidValueError("world too small for a route")

    def inside(i: int, j: int) -> bool:
        return i_range[0] <= i <= i_range[1] and j_range[0] <= j <= j_range[1]

    ni, nj, h = _start(rng, inside, i_range, j_range)
    if with_stops:  # distance from the start to the first intersection's curb
        run_in = (rng.uniform(5.0, 10.0) if n_frames < 300 else rng.uniform(10.0, 35.0)) + STOP_SETBACK_M
    else:
        run_in = rng.uniform(8.0, 30.0)
    cx, cz = world.street_x(ni), world.street_z(nj)
    yaw = h * math.pi / 2
    dx, dz = _DIRS[h]
    rx, rz = dz, -dx  # right vector
    px, pz = cx + lane * rx - (road_half + run_in) * dx, cz + lane * rz - (road_half + run_in) * dz  # start
    plan = _Plan()
    plan.pick_cruise(rng, 0.0)
    pending: list[int] = [int(rng.choice([-1, 1]))]  # turn directions still owed: one L and one R first
    pending.append(-pending[0])
    k = 0
    while True:
        # current position (px, pz) lies on the incoming lane of node (ni, nj), heading h
        cx, cz = world.street_x(ni), world.street_z(nj)
        dx, dz = _DIRS[h]
        along_pos = (px - cx) * dx + (pz - cz) * dz
        if with_stops and (k == 0 or rng.random() < 0.3):
            plan.stop_s.append(plan.s_cur + (-(road_half + STOP_SETBACK_M) - along_pos))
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
            qx = cx + lane * rx - turn * lane * dx  # corner of the incoming and outgoing lane lines
            qz = cz + lane * rz - turn * lane * dz
            tx, tz = qx - curve.tangent * dx, qz - curve.tangent * dz  # curve entry
            ln = (tx - px) * dx + (tz - pz) * dz
            if ln > 1e-9:
                plan.segs.append(_Seg(plan.s_cur, ln, px, pz, yaw))
                plan.s_cur += ln
            plan.segs.append(_Seg(plan.s_cur, curve.length, tx, tz, yaw, curve, float(turn)))
            v_turn = min(4.5, math.sqrt(2.0 * (r_right if turn > 0 else r_left)))  # ~2 m/s^2 lateral
            plan.turn_limits.append((plan.s_cur, plan.s_cur + curve.length, v_turn))
            plan.s_cur += curve.length
            h = (h + turn) % 4
            yaw += turn * math.pi / 2
            ndx, ndz = _DIRS[h]
            px, pz = qx + curve.tangent * ndx, qz + curve.tangent * ndz
            plan.pick_cruise(rng, plan.s_cur)
        elif rng.random() < 0.5:
            plan.pick_cruise(rng, plan.s_cur + max(0.0, -along_pos))  # new cruise speed past the intersection
        dxh, dzh = _DIRS[h]
        ni, nj = ni + int(dxh), nj + int(dzh)
        k += 1
        if plan.s_cur + abs((world.street_x(ni) - px) * dxh + (world.street_z(nj) - pz) * dzh) > need_len:
            break
    plan.segs.append(_Seg(plan.s_cur, need_len * 2.0 + 200.0, px, pz, yaw))
    return plan


_A_ACC, _A_DEC = 2.0, 2.5  # m/s^2: acceleration and braking limits
_DS = 0.05  # m: resolution of the speed-limit profile


def _speed_limits(plan: _Plan) -> np.ndarray:
    """Speed limit over s (every ``_DS`` m): cruise plateaus, turn limits, then a backward braking pass."""
    total = plan.segs[-1].s0 + plan.segs[-1].length
    sg = np.arange(0.0, total, _DS)
    bp = np.array([c[0] for c in plan.cruise])
    vc = np.array([c[1] for c in plan.cruise])
    vmax = vc[np.clip(np.searchsorted(bp, sg, side="right") - 1, 0, len(vc) - 1)]
    for (s0, s1, vt) in plan.turn_limits:
        vmax[(sg >= s0 - 1.0) & (sg <= s1 + 1.0)] = np.minimum(vmax[(sg >= s0 - 1.0) & (sg <= s1 + 1.0)], vt)
    g = vmax ** 2 + 2.0 * _A_DEC * sg
    return np.sqrt(np.maximum(np.minimum.accumulate(g[::-1])[::-1] - 2.0 * _A_DEC * sg, 0.0))


def _simulate(vprof: np.ndarray, stop_s: list[float], rng: np.random.Generator, fps: float, n_frames: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Drive the limits in sub-steps, holding each stop for 1.7-2.6 s, then smooth the speed
    over 0.5 s (continuous acceleration, exact zeros kept). Returns arc length and speed per frame."""
    sub = 10
    hstep = 1.0 / (fps * sub)
    half_win = int(round(0.25 / hstep))
    n_steps = (n_frames - 1) * sub + 1 + 2 * half_win
    v_raw = np.zeros(n_steps)
    s_raw = np.zeros(n_steps)
    s_pos, v = 0.0, float(vprof[0])
    if stop_s:
        v = min(v, math.sqrt(2.0 * _A_DEC * max(stop_s[0], 0.0)))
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
            lim = vprof[min(int(s_pos / _DS), len(vprof) - 1)]
            if stop_i < len(stop_s):
                rem = stop_s[stop_i] - s_pos
                lim = min(lim, math.sqrt(2.0 * _A_DEC * max(rem, 0.0)))
                if rem < 0.005 or (rem < 0.05 and v < 0.05):
                    s_pos = max(s_pos, stop_s[stop_i]) if rem < 0 else stop_s[stop_i]
                    v = 0.0
                    hold = float(rng.uniform(1.7, 2.6))
                    v_raw[n], s_raw[n] = 0.0, s_pos
                    continue
            v = max(min(v + _A_ACC * hstep, lim), 0.0)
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
    return s_s[::sub][:n_frames], v_s[::sub][:n_frames]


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
    duration = (n_frames - 1) / fps
    plan = _plan_route(world, rng, n_frames, stops and n_frames >= 60, need_len=12.5 * (duration + 2.0) + 80.0)
    s_f, v_f = _simulate(_speed_limits(plan), plan.stop_s, rng, fps, n_frames)
    x, z, yw, kap = _eval_path(plan.segs, s_f)
    yaw_w = np.angle(np.exp(1j * yw))
    return Trajectory(
        times=np.arange(n_frames, dtype=np.float64) / fps,
        position=np.stack([x, z], axis=1),
        yaw=yaw_w.astype(np.float64),
        speed=v_f.astype(np.float64),
        yaw_rate=(kap * v_f).astype(np.float64),
    )
