"""KITTI odometry metrics: ATE, the devkit's segment errors, RPE.

Written here because no maintained Python package implements the KITTI
devkit's segment rule (and its 32-bit arithmetic) exactly; evo's RPE over
metric deltas is a different quantity. Vectorised: segment end frames by
``searchsorted`` over cumulative path length, all segment errors at once.

Protocol (Huangying-Zhan/kitti-odom-eval, which the paper's numbers come from):
both trajectories re-expressed relative to their first evaluated frame, the
prediction aligned (none / scale / 6dof / 7dof Umeyama on positions), then

- ATE: RMSE of position differences;
- segment errors: for first frames 0, 10, 20, ... of the ground truth and
  lengths 100..800 m, the end frame is the first whose ground-truth path length
  exceeds the start's by more than the length; error = inv(dPred) dGT,
  rotation angle and translation norm divided by the length; Trans. err. (%)
  and Rot. err. (deg/100m) are means over all segments;
- RPE: mean translation (m) and rotation (deg) of inv(dGT) dPred over
  consecutive frames;
- total turn: the sum of the yaw of inv(T_t) T_{t+1} over successive evaluated
  frames, of the prediction and of the ground truth, and their difference in %
  of the true turn (whether a model learned the turn, not only the speed).

``precision="devkit"`` reproduces the official C++ ``evaluate_odometry``: path
lengths accumulated in 32-bit floats, errors computed in 32-bit floats, no
re-expression (the devkit does none), means accumulated in float32.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from orbsfm.core.trajectory import ALIGNMENTS, fit_alignment, total_turn
from orbsfm.errors import InvalidValueError
from orbsfm.protocol import DEVKIT_LENGTHS_M, PAPER_ALIGNMENT, PRECISIONS

LENGTHS_M = DEVKIT_LENGTHS_M
STEP_FRAMES = 10
MIN_TURN_DEG = 1.0  # below this true turn, a turn error in % of it is not reported


@dataclass(frozen=True)
class Segments:
    """Per-segment errors, the rows of the devkit's ``errors/NN.txt``.

    Attributes (all (M,)):
        first_frame: frame index of the segment start.
        r_err: rotation error / length, rad/m.
        t_err: translation error / length (a fraction; x100 for %).
        length: segment length, m.
        speed: length / (0.1 s * frames in the segment), m/s.
    """

    first_frame: np.ndarray
    r_err: np.ndarray
    t_err: np.ndarray
    length: np.ndarray
    speed: np.ndarray

    def __len__(self) -> int:
        return len(self.first_frame)

    def to_text(self) -> str:
        """The devkit's ``errors/NN.txt`` format: ``%d %f %f %f %f`` a row."""
        return "".join(f"{int(f)} {r:f} {t:f} {n:f} {s:f}\n" for f, r, t, n, s in
                       zip(self.first_frame, self.r_err, self.t_err, self.length, self.speed))


@dataclass(frozen=True)
class Evaluation:
    """Metrics of one predicted trajectory against ground truth.

    Segment metrics are None (with ``segment_note`` saying why) when no
    segment of the shortest length (100 m by the devkit) fits in the trajectory.
    ``turn_deg`` and ``turn_gt_deg`` are the total turns (degrees, positive =
    right) of the prediction and the ground truth over the evaluated frames;
    ``turn_error_pct`` is 100 |turn - turn_gt| / |turn_gt|, None when the true
    turn is under ``MIN_TURN_DEG``.
    """

    ate_m: float
    t_err_pct: float | None
    r_err_deg_per_100m: float | None
    rpe_trans_m: float
    rpe_rot_deg: float
    turn_deg: float
    turn_gt_deg: float
    turn_error_pct: float | None
    segments: int
    frames: int
    align: str
    precision: str
    scale: float
    segment_note: str | None = None
    segment_lengths_m: tuple[float, ...] = LENGTHS_M
    per_segment: Segments | None = field(default=None, repr=False, compare=False)
    # per consecutive pair: its first frame, translation (m) and rotation (deg) error (what RPE averages)
    pair_frames: np.ndarray | None = field(default=None, repr=False, compare=False)
    pair_trans_m: np.ndarray | None = field(default=None, repr=False, compare=False)
    pair_rot_deg: np.ndarray | None = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("per_segment", "pair_frames", "pair_trans_m", "pair_rot_deg"):
            d.pop(k)
        return d

    def rpe_split(self, flagged: np.ndarray) -> dict[str, Any]:
        """RPE over the pairs whose first frame is ``flagged`` ((N,) bool over the ground truth's
        frames) and over the others: {"pairs": [flagged, others], "rpe_trans_m": [...], "rpe_rot_deg": [...]}
        (None where a side has no pair)."""
        assert self.pair_frames is not None and self.pair_trans_m is not None and self.pair_rot_deg is not None
        on = np.asarray(flagged, bool)[self.pair_frames]

        def mean(v: np.ndarray) -> float | None:
            return float(v.mean()) if len(v) else None

        return {"pairs": [int(on.sum()), int((~on).sum())],
                "rpe_trans_m": [mean(self.pair_trans_m[on]), mean(self.pair_trans_m[~on])],
                "rpe_rot_deg": [mean(self.pair_rot_deg[on]), mean(self.pair_rot_deg[~on])]}


def trajectory_distances(positions: np.ndarray, precision: str = "double") -> np.ndarray:
    """(N,) cumulative path length of (N, 3) positions.

    In devkit mode each step is computed in double and the running sum stored
    in a 32-bit float, as ``trajectoryDistances`` does (``vector<float>``).
    """
    steps = np.sqrt((np.diff(positions, axis=0) ** 2).sum(axis=1))
    if precision == "double":
        return np.concatenate([[0.0], np.cumsum(steps)])
    # storing into array('f') rounds to float32, exactly the C++ push_back(float)
    dist = array("f", bytes(4 * len(positions)))
    acc = 0.0
    for i, s in enumerate(steps.tolist(), start=1):
        dist[i] = acc + s
        acc = dist[i]
    return np.frombuffer(dist, dtype=np.float32).astype(np.float64)


def segment_errors(gt: np.ndarray, pred: np.ndarray, present: np.ndarray | None = None,
                   precision: str = "double", lengths: tuple[float, ...] = LENGTHS_M,
                   step: int = STEP_FRAMES, inverses: tuple[np.ndarray, np.ndarray] | None = None) -> Segments:
    """The KITTI devkit's segment errors.

    Args:
        gt: (N, 4, 4) ground-truth poses of frames 0..N-1.
        pred: (N, 4, 4) predicted poses (rows of missing frames are ignored).
        present: (N,) bool, frames the prediction has; a segment counts only
            when its first and last frames are present. Default: all.
        precision: "double" (kitti-odom-eval) or "devkit" (the C++ devkit's floats).
        inverses: (inv(gt), inv(pred)) when the caller has them (double precision).

    Double precision inverts every pose once and composes, inv(dPred) dGT =
    inv(P_l) P_f inv(G_f) G_l; devkit precision inverts the deltas as the C++ does.
    """
    if precision not in PRECISIONS:
        raise InvalidValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if gt.shape != pred.shape or gt.ndim != 3 or gt.shape[1:] != (4, 4):
        raise InvalidValueError(f"gt and pred must both be (N, 4, 4), got {gt.shape} and {pred.shape}")
    n = len(gt)
    dist = trajectory_distances(gt[:, :3, 3], precision)
    first = np.arange(0, n, step)
    lens = np.asarray(lengths, dtype=np.float64)
    # dist[first_frame] + len: float operands in the C++, but the reference devkit
    # output matches one more row (14,566 of 14,567) when the sum keeps excess
    # precision, as an x87 build does; so it is not rounded to float here.
    thr = dist[first, None] + lens[None, :]
    last = np.searchsorted(dist, thr, side="right")  # first index with dist > thr
    f = np.broadcast_to(first[:, None], last.shape).ravel()
    L = np.broadcast_to(lens[None, :], last.shape).ravel()
    last = last.ravel()
    keep = last < n
    if present is not None:
        keep &= present[f] & present[np.minimum(last, n - 1)]
    f, L, last = f[keep], L[keep], last[keep]
    if precision == "devkit":
        err = between(between(pred[f], pred[last]), between(gt[f], gt[last]))
    else:
        inv_gt, inv_pred = inverses if inverses is not None else (affine_inverse(gt), affine_inverse(pred))
        err = (inv_pred[last] @ pred[f]) @ (inv_gt[f] @ gt[last])
    frames = (last - f + 1).astype(np.float64)
    if precision == "double":
        d = 0.5 * (err[:, 0, 0] + err[:, 1, 1] + err[:, 2, 2] - 1.0)
        r = np.arccos(np.clip(d, -1.0, 1.0)) / L
        t = np.sqrt((err[:, :3, 3] ** 2).sum(axis=1)) / L
        speed = L / (0.1 * frames)
    else:
        f32 = np.float32
        a, b, c = (err[:, i, i].astype(f32) for i in range(3))
        d = (0.5 * ((a + b + c).astype(np.float64) - 1.0)).astype(f32)
        r = np.arccos(np.clip(d, f32(-1.0), f32(1.0))) / L.astype(f32)
        dx, dy, dz = (err[:, i, 3].astype(f32) for i in range(3))
        t = np.sqrt(dx * dx + dy * dy + dz * dz) / L.astype(f32)
        speed = (L / (0.1 * frames)).astype(f32)
    return Segments(f.astype(np.int64), np.asarray(r, np.float64), np.asarray(t, np.float64), L,
                    np.asarray(speed, np.float64))


def mean_segment_errors(segments: list[Segments] | Segments, precision: str = "double") -> tuple[float, float]:
    """(mean t_err, mean r_err) over all segments, as the devkit's ``stats.txt``."""
    if isinstance(segments, Segments):
        segments = [segments]
    t = np.concatenate([s.t_err for s in segments])
    r = np.concatenate([s.r_err for s in segments])
    if len(t) == 0:
        return math.nan, math.nan
    if precision == "devkit":  # float accumulators, summed in order
        n = np.float32(len(t))
        return (float(np.cumsum(t.astype(np.float32), dtype=np.float32)[-1] / n),
                float(np.cumsum(r.astype(np.float32), dtype=np.float32)[-1] / n))
    return float(t.mean()), float(r.mean())


def affine_inverse(T: np.ndarray) -> np.ndarray:
    """Exact inverse of (..., 4, 4) matrices with last row (0, 0, 0, 1).

    The 3x3 block is inverted through its adjugate (its true inverse, not its
    transpose: see ``between``), vectorised; about 10x faster than
    ``np.linalg.inv`` on a stack of 4x4 matrices.
    """
    A = T[..., :3, :3]
    c0 = np.cross(A[..., 1, :], A[..., 2, :])
    c1 = np.cross(A[..., 2, :], A[..., 0, :])
    c2 = np.cross(A[..., 0, :], A[..., 1, :])
    det = (A[..., 0, :] * c0).sum(-1)
    inv3 = np.stack([c0, c1, c2], axis=-1) / det[..., None, None]
    out = np.zeros(T.shape)
    out[..., :3, :3] = inv3
    out[..., :3, 3] = -(inv3 @ T[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def between(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """inv(A) @ B for (..., 4, 4) poses.

    A general inverse, not the rigid shortcut [R^T, -R^T t]: pose files carry
    9 significant digits, so R^T differs from inv(R) by ~1e-9, which is not
    negligible against 1 - cos(angle) of a small rotation error (the
    rigid shortcut moves sequence 03's Rot. err. by 1 %).
    """
    return np.linalg.inv(A) @ B


def _rotation_angle(R: np.ndarray) -> np.ndarray:
    d = 0.5 * (R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0)
    return np.arccos(np.clip(d, -1.0, 1.0))


def evaluate(gt: np.ndarray, pred: np.ndarray, frames: np.ndarray | None = None, align_mode: str = PAPER_ALIGNMENT,
             precision: str = "double", lengths: tuple[float, ...] = LENGTHS_M) -> Evaluation:
    """All metrics of one sequence.

    Args:
        gt: (N, 4, 4) ground truth, frames 0..N-1.
        pred: (M, 4, 4) prediction of frames ``frames`` (default 0..M-1, M = N).
        frames: (M,) increasing frame indices into ``gt``; missing frames are
            simply not evaluated (as kitti-odom-eval does).
        align_mode: none | scale | 6dof | 7dof.
        precision: double | devkit.
        lengths: segment lengths in m (the devkit's 100..800; shorter ones for
            trajectories under 100 m, such as the synthetic default's).
    """
    # One function on purpose: the protocol's steps in the order kitti-odom-eval runs them
    # (align, ATE, segments, RPE), each a few lines over the same aligned arrays.
    lengths = tuple(float(v) for v in lengths)
    if not lengths or min(lengths) <= 0:
        raise InvalidValueError(f"segment lengths must be positive, got {lengths}")
    if align_mode not in ALIGNMENTS:
        raise InvalidValueError(f"alignment must be one of {ALIGNMENTS}, got {align_mode!r}")
    if precision not in PRECISIONS:
        raise InvalidValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    gt = np.asarray(gt, np.float64)
    pred = np.asarray(pred, np.float64)
    frames = np.arange(len(pred)) if frames is None else np.asarray(frames, np.int64)
    if len(frames) != len(pred):
        raise InvalidValueError(f"{len(frames)} frame indices for {len(pred)} poses")
    if len(pred) < 2:
        raise InvalidValueError("at least 2 predicted poses are needed")
    if frames[-1] >= len(gt) or frames[0] < 0:
        raise InvalidValueError(f"predicted frames {frames[0]}..{frames[-1]} outside ground truth 0..{len(gt) - 1}")
    g = gt[frames]
    if precision == "devkit" and align_mode == "none":
        base, aligned, scale = np.eye(4), pred, 1.0  # the devkit re-expresses nothing
    else:
        base = between(g[0], np.eye(4))
        p_rel = between(pred[0], pred)
        scale, R, t = fit_alignment(p_rel[:, :3, 3], (base @ g)[:, :3, 3], align_mode)
        aligned = p_rel.copy()
        aligned[:, :3, :3] = R @ p_rel[:, :3, :3]
        aligned[:, :3, 3] = scale * p_rel[:, :3, 3] @ R.T + t
    g_rel = base @ g
    ate = float(np.sqrt(((aligned[:, :3, 3] - g_rel[:, :3, 3]) ** 2).sum(axis=1).mean()))

    consecutive = np.flatnonzero(np.diff(frames) == 1)
    inv_g, inv_a = affine_inverse(g_rel), affine_inverse(aligned)
    i, j = consecutive, consecutive + 1
    # inv(inv(G_i) G_j) inv(P_i) P_j = inv(G_j) G_i inv(P_i) P_j
    rel_err = (inv_g[j] @ g_rel[i]) @ (inv_a[i] @ aligned[j])
    pair_t = np.sqrt((rel_err[:, :3, 3] ** 2).sum(axis=1))
    pair_r = np.degrees(_rotation_angle(rel_err))
    rpe_t = float(pair_t.mean()) if len(consecutive) else math.nan
    rpe_r = float(pair_r.mean()) if len(consecutive) else math.nan

    # total turn over successive evaluated frames (a gap of missing frames is one step),
    # from the unaligned poses: relative rotations are alignment-free, as neither a
    # rigid nor a similarity transform of a whole trajectory changes inv(T_t) T_{t+1}
    turn, turn_gt = total_turn(pred), total_turn(g)
    turn_err = 100.0 * abs(turn - turn_gt) / abs(turn_gt) if abs(turn_gt) >= MIN_TURN_DEG else None

    # segments run over the ground truth's own frame numbering (its full path length)
    full_gt = base @ gt
    full_pred = np.tile(np.eye(4), (len(gt), 1, 1))
    full_pred[frames] = aligned
    present = np.zeros(len(gt), bool)
    present[frames] = True
    inverses = None
    if precision == "double":
        inv_full_gt = affine_inverse(full_gt) if len(frames) != len(gt) else inv_g
        inv_full_pred = np.tile(np.eye(4), (len(gt), 1, 1))
        inv_full_pred[frames] = inv_a
        inverses = (inv_full_gt, inv_full_pred)
    seg = segment_errors(full_gt, full_pred, present, precision, lengths=lengths, inverses=inverses)
    if len(seg):
        t_mean, r_mean = mean_segment_errors(seg, precision)
        t_pct, r_deg, note = t_mean * 100.0, math.degrees(r_mean) * 100.0, None
    else:
        span = trajectory_distances(g[:, :3, 3])[-1]
        t_pct = r_deg = None
        note = (f"no segment of {min(lengths):g} m or more: the evaluated ground-truth path is "
                f"{span:.1f} m long")
    return Evaluation(ate_m=ate, t_err_pct=t_pct, r_err_deg_per_100m=r_deg, rpe_trans_m=rpe_t,
                      rpe_rot_deg=rpe_r, turn_deg=turn, turn_gt_deg=turn_gt, turn_error_pct=turn_err,
                      segments=len(seg), frames=len(frames), align=align_mode,
                      precision=precision, scale=scale, segment_note=note, segment_lengths_m=lengths,
                      per_segment=seg, pair_frames=frames[consecutive], pair_trans_m=pair_t, pair_rot_deg=pair_r)
