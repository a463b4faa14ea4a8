"""What real driving has that a clean render lacks, each a knob under ``synthetic.effects``.

Every effect is a deterministic function of the sequence's seed and the frame
index, so the ground truth knows it exactly:

- ``exposure``: a per-frame camera gain ``exp(g_i)``, ``g`` a smooth random walk
  (AR(1), 1 s correlation) of standard deviation ``exposure`` (log units), as an
  auto-exposure hunting between frames: brightness constancy no longer holds;
- ``noise``: sensor noise, Gaussian, of standard deviation ``noise`` 8-bit levels,
  independent per pixel, channel and frame (two equal views are no longer
  identical, so "no motion while stopped" is no longer given by construction);
- ``suspension``: body pitch and roll, degrees, and ``heave`` (metres) from road
  bumps: the ego-motion gets all six degrees of freedom. Each is a sum of a slow
  sway and decaying bumps, driven by the distance travelled (a stopped car is
  still);
- ``traffic``: other vehicles that drive (:mod:`orbsfm.synth.traffic`), their
  pixels in a per-frame dynamic mask;
- ``sun_drift``: a sun whose azimuth turns (degrees a second): the light on each
  wall changes between frames, by the wall's orientation, not one gain for all;
- ``low_texture``: a share of the buildings' walls painted plain, with almost no
  texture for the dense photometric loss to hold on to;
- ``repetitive``: a share of the buildings' walls covered with one tile repeated
  exactly (a window grid with no noise), where matching features alias;
- ``sway``: small lateral motion, metres: the vehicle wanders in its lane, a slow
  sinusoid of the distance travelled (25-50 m wavelength), its heading following
  the wander's slope;
- ``blur``: motion blur, the camera's exposure time in seconds: each image is the
  mean of :data:`BLUR_SAMPLES` views at times spread over the exposure, centred on the
  frame's time (the pose its ground truth gives). Each view is the frame's own render
  moved with the true 3-D motion of every pixel's point (the camera carried along the
  route, the vehicles that drive moving too; a velocity-buffer blur,
  :func:`orbsfm.synth.layouts._sample_view`), one render a frame;
- ``grade``: a ground that rises and falls (:mod:`orbsfm.synth.terrain`), slopes up
  to ``grade`` (rise over run): the vehicle climbs and descends, pitching and rolling
  with the road, so its height changes over a route.

The vehicle pose of the trajectory (what every layout's ground truth is written
from) includes the suspension; the photometric effects touch the image only.
All off at 0 (the default): the render is then bit for bit what it was.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from orbsfm.errors import InvalidValueError

FPS = 10.0
BLUR_SAMPLES = 3
"""Views averaged into a motion-blurred image (odd: the middle one is the frame's own time)."""


@dataclass(frozen=True)
class Effects:
    """Amplitudes of the effects (0: off).

    Attributes:
        exposure: standard deviation of the per-frame log gain.
        noise: sensor noise standard deviation, 8-bit levels.
        suspension: pitch and roll amplitude, degrees.
        heave: body heave amplitude, metres.
        bump_every_m: mean distance between road bumps, metres.
        traffic: vehicles that drive, per route (:mod:`orbsfm.synth.traffic`).
        sun_drift: how fast the sun's azimuth turns, degrees a second: the light on each
            wall orientation changes from frame to frame, each differently.
        low_texture: the share of building walls painted a plain, almost uniform colour.
        repetitive: the share of building walls covered with one exactly repeated tile.
        grade: the steepest slope of the terrain, rise over run (0.06: 6 %).
        sway: lateral wander in the lane, metres (amplitude).
        blur: exposure time, seconds (0.02: a fifth of the 0.1 s between frames at 10 Hz).
    """

    exposure: float = 0.0
    noise: float = 0.0
    suspension: float = 0.0
    heave: float = 0.0
    bump_every_m: float = 15.0
    traffic: int = 0
    sun_drift: float = 0.0
    low_texture: float = 0.0
    repetitive: float = 0.0
    grade: float = 0.0
    sway: float = 0.0
    blur: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if getattr(self, f.name) < 0:
                raise InvalidValueError(f"synthetic.effects.{f.name} must be >= 0, got {getattr(self, f.name)}")
        for share in ("low_texture", "repetitive"):
            if getattr(self, share) > 1:
                raise InvalidValueError(f"synthetic.effects.{share} is a share in [0, 1], got {getattr(self, share)}")
        if self.low_texture + self.repetitive > 1:
            raise InvalidValueError("synthetic.effects.low_texture + repetitive is a share of the walls, at most 1, "
                                    f"got {self.low_texture + self.repetitive}")
        if self.blur >= 1.0 / FPS:
            raise InvalidValueError(f"synthetic.effects.blur is an exposure time shorter than a frame "
                                    f"({1.0 / FPS} s), got {self.blur}")
        if self.grade > 0.15:
            raise InvalidValueError(f"synthetic.effects.grade is a slope up to 0.15 (15 %), got {self.grade}")
        if self.bump_every_m <= 0:
            raise InvalidValueError(f"synthetic.effects.bump_every_m must be > 0, got {self.bump_every_m}")

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any] | None) -> "Effects":
        m = dict(m or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(m) - names)
        if unknown:
            raise InvalidValueError(f"synthetic.effects: unknown key(s) {unknown}; allowed: {sorted(names)}")
        return cls(**{k: int(v) if k == "traffic" else float(v) for k, v in m.items()})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @property
    def photometric(self) -> bool:
        return self.exposure > 0 or self.noise > 0

    @property
    def moves_body(self) -> bool:
        return self.suspension > 0 or self.heave > 0


def exposure_offsets(effects: Effects) -> np.ndarray:
    """Seconds from the frame's time of the renders averaged into one image: (1,) zeros
    without blur, else :data:`BLUR_SAMPLES` evenly over the exposure, centred on 0."""
    if effects.blur == 0:
        return np.zeros(1)
    k = np.arange(BLUR_SAMPLES)
    return ((k + 0.5) / BLUR_SAMPLES - 0.5) * effects.blur


def _rng(seed: int, *stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0xEFFEC7, *stream]))


def exposure_gains(effects: Effects, seed: int, n: int) -> np.ndarray:
    """(n,) float64 camera gain per frame: ``exp(g)``, g an AR(1) walk (1 s correlation) of
    standard deviation ``effects.exposure``; all ones when off."""
    if effects.exposure == 0 or n == 0:
        return np.ones(n)
    a = float(np.exp(-1.0 / FPS))  # 1 s correlation at 10 Hz
    e = _rng(seed, 1).standard_normal(n)
    g = np.empty(n)
    g[0] = e[0]
    for i in range(1, n):
        g[i] = a * g[i - 1] + np.sqrt(1 - a * a) * e[i]
    return np.exp(effects.exposure * g)


def apply_photometric(rgb: np.ndarray, effects: Effects, seed: int, frame: int, gain: float,
                      camera: int = 0) -> np.ndarray:
    """The camera's view of a clean render: ``rgb`` (H, W, 3) uint8 times ``gain``, plus sensor
    noise (seeded by sequence, frame and camera), rounded and clipped to uint8."""
    if not effects.photometric:
        return rgb
    img = rgb.astype(np.float32) * np.float32(gain)
    if effects.noise > 0:
        img += np.float32(effects.noise) * _rng(seed, 2, frame, camera).standard_normal(img.shape, dtype=np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _distance(position: np.ndarray) -> np.ndarray:
    """(N,) distance travelled along (N, 2) ground positions, from 0."""
    step = np.linalg.norm(np.diff(position, axis=0), axis=1) if len(position) > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(step)])


def body_motion(effects: Effects, seed: int, position: np.ndarray) -> np.ndarray:
    """(N, 3) float64 pitch (rad, + = nose down), roll (rad, + = right side down) and heave
    (m, + = up) of the body over the ground, as functions of the distance travelled.

    Each is a slow sway (wavelength 20-40 m) plus bumps spaced ``bump_every_m`` on average,
    each a decaying oscillation of the suspension (1.2 m wavelength at speed, 3 m decay)
    that starts as the wheels cross it; the pitch lags the heave by a quarter wave.
    """
    n = len(position)
    out = np.zeros((n, 3))
    if not effects.moves_body or n == 0:
        return out
    s = _distance(position)
    rng = _rng(seed, 3)
    amp = np.array([np.radians(effects.suspension), np.radians(effects.suspension), effects.heave])
    for k in range(3):
        lam, phase = rng.uniform(20.0, 40.0), rng.uniform(0, 2 * np.pi)
        out[:, k] = 0.4 * amp[k] * np.sin(2 * np.pi * s / lam + phase)
    n_bumps = int(np.ceil(s[-1] / effects.bump_every_m)) + 1
    starts = np.sort(rng.uniform(0.0, max(s[-1], 1.0), n_bumps))
    sizes = rng.uniform(0.5, 1.0, (n_bumps, 3)) * rng.choice([-1.0, 1.0], (n_bumps, 3))
    for b, s0 in enumerate(starts):
        d = s - s0
        on = d > 0
        decay = np.exp(-d[on] / 3.0)
        wave = 2 * np.pi * d[on] / 1.2
        out[on, 0] += 0.6 * amp[0] * sizes[b, 0] * decay * np.sin(wave)
        out[on, 1] += 0.6 * amp[1] * sizes[b, 1] * decay * np.sin(wave)
        out[on, 2] += 0.6 * amp[2] * abs(sizes[b, 2]) * decay * (1 - np.cos(wave)) * 0.5
    return out


def lane_sway(effects: Effects, seed: int, traj):
    """``traj`` (a :class:`~orbsfm.synth.scene.Trajectory`) wandering ``effects.sway`` metres
    across its lane: ``d(s) = sway sin(2 pi s / lambda + phi)`` to the right of the path at
    distance s, the heading turned by ``atan(dd/ds)``; the trajectory itself when off. A stopped
    vehicle does not wander (s stands still)."""
    from dataclasses import replace

    if effects.sway == 0:
        return traj
    rng = _rng(seed, 5)
    lam, phase = rng.uniform(25.0, 50.0), rng.uniform(0, 2 * np.pi)
    pos, yaw = np.asarray(traj.position, dtype=np.float64), np.asarray(traj.yaw, dtype=np.float64)
    s = _distance(pos)
    k = 2 * np.pi / lam
    d, slope = effects.sway * np.sin(k * s + phase), effects.sway * k * np.cos(k * s + phase)
    right = np.stack([np.cos(yaw), -np.sin(yaw)], axis=1)
    return replace(traj, position=pos + d[:, None] * right, yaw=yaw + np.arctan(slope))


def body_transforms(motion: np.ndarray) -> np.ndarray:
    """(N, 4, 4) body-to-vehicle transforms of :func:`body_motion`'s (N, 3): vehicle frame
    x right, y down, z forward; pitch about x (nose down), roll about z (right side down),
    heave along -y, about the point on the ground below the reference point."""
    n = len(motion)
    T = np.tile(np.eye(4), (n, 1, 1))
    for i, (p, r, h) in enumerate(motion):
        cp, sp, cr, sr = np.cos(p), np.sin(p), np.cos(r), np.sin(r)
        Rx = np.array([[1, 0, 0], [0, cp, sp], [0, -sp, cp]])  # + p: z forward tips towards +y (down)
        Rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])  # + r: x right tips towards +y (down)
        T[i, :3, :3] = Rz @ Rx
        T[i, 1, 3] = -h
    return T


def plain_walls(world, effects: Effects, seed: int):
    """``world`` with a share ``effects.low_texture`` of its buildings' walls (chosen by ``seed``)
    painted one new, almost uniform texture (2 % noise), and a share ``effects.repetitive``
    (other walls) covered with one exactly repeated tile; the world itself when both are off."""
    from dataclasses import replace

    from orbsfm.synth.scene import FACADE_TEXEL_M, KIND_BUILDING
    from orbsfm.synth.textures import plain_texture, repetitive_texture

    if effects.low_texture == 0 and effects.repetitive == 0:
        return world
    rng = _rng(seed, 4)
    walls = np.flatnonzero(world.kind == KIND_BUILDING)
    draw = rng.random(len(walls))  # one draw a wall: the plain ones first, the repetitive next
    side, textures = world.side_tex.copy(), list(world.textures)
    for lo, hi, tex in ((0.0, effects.low_texture, None), (effects.low_texture,
                                                           effects.low_texture + effects.repetitive, "rep")):
        if hi <= lo:
            continue
        if tex is None:
            texture = plain_texture(rng, 128, FACADE_TEXEL_M * 8, (0.72, 0.70, 0.66), 0.02, 16)
        else:
            texture = repetitive_texture(128, FACADE_TEXEL_M * 8, 16, (0.66, 0.62, 0.58))
        side[walls[(draw >= lo) & (draw < hi)]] = len(textures)
        textures.append(texture)
    return replace(world, side_tex=side, textures=tuple(textures))
