"""The paper's two claims, read off a table over seeds and routes, in plain words.

- **ORB guidance**: each ORB-guided PoseNet (concat, attention) against the baseline
  PoseNet, under the same adaptation. Different trainings, so unpaired: each side's
  ATE over its seeds x routes, as a fraction of the constant-velocity guess on the
  same route (routes differ in length; the guess puts them on one scale).
- **SOA**: each SOA setting against no adaptation of the same model (same seed, same
  route: paired), as the ratio of their ATEs. A setting with no gradient step (the
  BatchNorm-only control: train-mode batch statistics, one look) splits SOA's gain
  into what the statistics give and what the steps add.

Where the route's prepared store marks moving vehicles (synthetic traffic), a third
part says where each method's errors come from: the RPE of the frame pairs with
vehicles that drive in view against the other pairs of the same prediction.

A difference is called real only where it exceeds the spread: the larger of the two
standard deviations (ORB), or the ratio's own standard deviation around 1 (SOA).
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

from orbsfm.tables.stats import Spread

Table = Any  # orbsfm.tables.build.Table: its rows, row_keys and col_keys (not imported: build imports this)

GUIDED = ("concat", "attention")  # PoseNets that read ORB, each against "baseline"


def _spread(values: list[float]) -> Spread | None:
    return Spread.of(values)


def _ates(table: Table) -> dict[tuple[str, str], dict[tuple, float]]:
    """{(base run, adaptation): {(seed, column): ATE / guess ATE}} (ATE alone without a guess row)."""
    cols = table.col_keys
    guess = {tuple(r[k] for k in cols): r["ate_m"] for r in table.rows if r.get("kind") == "constant_velocity"}
    out: dict[tuple[str, str], dict[tuple, float]] = defaultdict(dict)
    for r in table.rows:
        if r.get("kind") != "model" or r.get("base_run") is None:
            continue
        col = tuple(r[k] for k in cols)
        ate = r["ate_m"]
        if guess:
            if not guess.get(col):
                continue
            ate = ate / guess[col]
        out[(r["base_run"], r.get("adaptation") or "none")][(r.get("seed"), col)] = ate
    return out


def _posenets(table: Table) -> dict[str, str]:
    return {r["base_run"]: r.get("posenet") for r in table.rows if r.get("base_run")}


def _steps(table: Table) -> dict[str, int | None]:
    return {r.get("adaptation") or "none": r.get("soa_steps") for r in table.rows if r.get("base_run")}


def _n_text(n: int, seeds: int, routes: int) -> str:
    return f"n = {n}: {seeds} seed{'s' * (seeds != 1)} x {routes} route{'s' * (routes != 1)}"


def orb_claims(table: Table, unit: str) -> list[str]:
    """One line per ORB-guided run against each baseline run, for every adaptation both have."""
    ates, posenets = _ates(table), _posenets(table)
    lines = []
    baselines = [r for r, p in posenets.items() if p == "baseline"]
    guided = [r for r, p in posenets.items() if p in GUIDED]
    for g in guided:
        for b in baselines:
            for adaptation in dict.fromkeys(a for run, a in ates if run == g):
                A, B = ates.get((g, adaptation)), ates.get((b, adaptation))
                if not A or not B:
                    continue
                sa, sb = _spread(list(A.values())), _spread(list(B.values()))
                assert sa is not None and sb is not None
                seeds = len({s for s, _ in A})
                routes = len({c for _, c in A})
                d = sa.mean - sb.mean
                spread = max(sa.std, sb.std)
                word = "lower" if d < 0 else "higher"
                if sa.n == 1 or sb.n == 1:
                    how = f"{word} by {abs(d):.3f}, one value each: no spread to compare with"
                elif abs(d) > spread:
                    how = f"{word} by more than the spread ({d:+.3f}, spread {spread:.3f})"
                else:
                    how = f"{word}, within the spread: not separated ({d:+.3f}, spread {spread:.3f})"
                where = "without adaptation" if adaptation == "none" else f"both under {adaptation}"
                name = g if posenets[g] == g else f"{g} ({posenets[g]})"
                lines.append(f"- **ORB guidance, {name} against {b}**, {where}: {unit} "
                             f"{sa.text(3)} against {sb.text(3)} ({_n_text(sa.n, seeds, routes)}); {g} is {how}.")
    return lines


def soa_claims(table: Table) -> list[str]:
    """One line per run and SOA setting: its ATE over no adaptation's, paired by seed and route;
    with a BatchNorm-only control, the share of SOA's gain (in log ATE) the statistics give."""
    ates, steps = _ates(table), _steps(table)
    lines = []
    for run in dict.fromkeys(r for r, _ in ates):
        none = ates.get((run, "none"))
        if not none:
            continue
        ratios: dict[str, dict[tuple, float]] = {}
        for (r, adaptation), vals in ates.items():
            if r != run or adaptation == "none":
                continue
            ratios[adaptation] = {k: v / none[k] for k, v in vals.items() if k in none and none[k] > 0}
        controls = [a for a in ratios if steps.get(a) == 0]
        for adaptation, rs in ratios.items():
            s = _spread(list(rs.values()))
            if s is None:
                continue
            seeds, routes = len({k[0] for k in rs}), len({k[1] for k in rs})
            kind = "the BatchNorm-only control" if steps.get(adaptation) == 0 else "SOA"
            if s.n == 1:
                how = "one value: no spread to compare with"
            elif abs(1 - s.mean) > s.std:
                how = ("lowers" if s.mean < 1 else "raises") + " the ATE by more than the spread"
            else:
                how = "within the spread of no change"
            line = (f"- **{kind}, {run}+{adaptation} against {run}** (paired by seed and route): ATE ratio "
                    f"{s.text(3)} ({_n_text(s.n, seeds, routes)}): {how}.")
            if steps.get(adaptation) and controls:
                c = controls[0]
                logs_soa = [math.log(v) for v in rs.values()]
                logs_bn = [math.log(ratios[c][k]) for k in rs if k in ratios[c]]
                gain = math.fsum(logs_soa) / len(logs_soa)
                if gain < 0 and logs_bn:
                    share = (math.fsum(logs_bn) / len(logs_bn)) / gain
                    if share >= 0:
                        line += (f" The BatchNorm statistics alone ({c}) give {share:.0%} of this gain in log "
                                 f"ATE; the gradient steps give the rest.")
                    else:
                        line += (f" The BatchNorm statistics alone ({c}) raise the ATE, by {-share:.0%} of this "
                                 f"gain in log ATE; the gradient steps give all of the gain and make up for that.")
            lines.append(line)
    return lines


def dynamic_claims(table: Table) -> list[str]:
    """An opening line, then one per method (run and adaptation) whose metric files split the RPE
    by moving vehicles in view (no such file: no line at all): the translational RPE of the pairs
    with them and without, each over the seeds x routes, and their ratio paired within each
    prediction."""
    split: dict[tuple[str, str], dict[tuple, tuple[float, float, int]]] = defaultdict(dict)
    cols = table.col_keys
    shares = set()
    for r in table.rows:
        d = r.get("dynamic_split")
        if r.get("kind") != "model" or r.get("base_run") is None or not d:
            continue
        on, off = d["rpe_trans_m"]
        if on is None or off is None or off <= 0:
            continue
        split[(r["base_run"], r.get("adaptation") or "none")][(r.get("seed"), tuple(r[k] for k in cols))] = (
            on, off, d["pairs"][0])
        shares.add(d.get("share_threshold"))
    if not split:
        return []
    share = " or ".join(f"{v:.1%}" for v in sorted(x for x in shares if x is not None)) or "a share"
    lines = ["Where the errors come from: the translational RPE (one frame to the next, after the table's "
             f"alignment) of each prediction, split by whether vehicles that drive cover at least {share} of "
             "the pair's first frame (the prepared store's dynamic mask); the ratio is paired within each "
             "prediction.", ""]
    for (run, adaptation), cells in split.items():
        on = _spread([v[0] for v in cells.values()])
        off = _spread([v[1] for v in cells.values()])
        ratio = _spread([v[0] / v[1] for v in cells.values()])
        assert on is not None and off is not None and ratio is not None
        seeds, routes = len({k[0] for k in cells}), len({k[1] for k in cells})
        if ratio.n == 1:
            how = "one value: no spread to compare with"
        elif abs(ratio.mean - 1) > ratio.std:
            how = ("larger" if ratio.mean > 1 else "smaller") + " with vehicles in view, by more than the spread"
        else:
            how = "within the spread of equal"
        label = run if adaptation == "none" else f"{run}+{adaptation}"
        lines.append(f"- **Moving vehicles, {label}**: RPE {on.text(4)} m on the frame pairs with vehicles that "
                     f"drive in view ({sum(v[2] for v in cells.values())} pairs) against {off.text(4)} m on the "
                     f"others; ratio {ratio.text(2)} ({_n_text(ratio.n, seeds, routes)}): {how}.")
    return lines


def claims_section(table: Table) -> list[str]:
    """The section "The paper's claims" of a table's Markdown (empty if the table holds none)."""
    guess = any(r.get("kind") == "constant_velocity" for r in table.rows)
    unit = "ATE / the guess's ATE" if guess else "ATE (m)"
    lines = orb_claims(table, unit) + soa_claims(table)
    movers = dynamic_claims(table)
    if movers:
        lines += ["", *movers]
    if not lines:
        return []
    return ["## The paper's claims, as this table measures them", "",
            "ORB guidance compares different trainings (unpaired: each side over its seeds and routes, "
            + ("as a fraction of the constant-velocity guess on the same route" if guess else "in metres")
            + "); SOA compares one model with and without adaptation (paired: same seed, same route). "
            "A difference counts only where it exceeds the spread (the larger standard deviation; for a "
            "ratio, its distance from 1 against its own standard deviation).", "", *lines, ""]
