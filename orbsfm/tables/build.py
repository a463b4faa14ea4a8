"""Tables I-III: tidy CSV rows from metric files, a Markdown table in the paper's layout.

A table is described by a :class:`orbsfm.tables.spec.TableSpec` (made from
the config): its name and cells, each one method (or SOA variant) on one
sequence, naming the metric file and the prediction and ground truth it came
from. The tables differ only in their :class:`~orbsfm.tables.spec.Layout`:

    table1  row (method,)                         column (sequence,)
    table2  row (iterations, selective, frames)   column (sequence,)
    table3  row (method,)                         column (scene, condition)
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence


from orbsfm.errors import InputError
from orbsfm.io.readers import read_json
from orbsfm.tables.claims import claims_section
from orbsfm.tables.spec import LAYOUTS, Layout, TableSpec, method_label
from orbsfm.tables.stats import Spread

if TYPE_CHECKING:
    from orbsfm.provenance.trace import ProvenanceGraph

METRICS = ("ate_m", "t_err_pct", "r_err_deg_per_100m")
METRIC_NAMES = {"ate_m": "ATE (m)", "t_err_pct": "Trans. err. (%)", "r_err_deg_per_100m": "Rot. err. (deg/100m)"}
TURNS = ("turn_deg", "turn_gt_deg")  # total turn of the prediction and of the ground truth, degrees (+ = right)
PROTOCOL = ("run", "adapt_id", "align", "precision", "segment_lengths_m", "frames_evaluated", "seed", "code_version")
REFERENCE_METHODS = {"constant velocity"}  # shown, never bold: the guess every method must beat


@dataclass
class Table:
    """The rows of one table (dicts with the CSV's columns) and what they were read from."""

    name: str
    rows: list[dict[str, Any]]
    row_keys: tuple[str, ...]
    col_keys: tuple[str, ...]
    protocol: dict[str, Any] = field(default_factory=dict)

    @property
    def columns(self) -> list[str]:
        return [*self.row_keys, *self.col_keys, *METRICS, *TURNS, *PROTOCOL]

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: _csv_value(r.get(k)) for k in self.columns})
        return buf.getvalue()

    @property
    def layout(self) -> Layout:
        return LAYOUTS[self.name]

    def values(self, row: tuple, col: tuple, metric: str) -> list[float]:
        """The metric of every seed of one cell, in seed order (NaN left out)."""
        out = []
        for r in self.rows:
            if tuple(r[k] for k in self.row_keys) == row and tuple(r[k] for k in self.col_keys) == col:
                v = r.get(metric)
                if v is not None and not (isinstance(v, float) and math.isnan(v)):
                    out.append(float(v))
        return out

    def stat(self, row: tuple, col: tuple, metric: str) -> Spread | None:
        """Mean, standard deviation and n over the seeds of one cell (None: no value)."""
        return Spread.of(self.values(row, col, metric))

    def cell(self, row: tuple, col: tuple, metric: str) -> float | None:
        """The cell's mean over its seeds (its one value with one seed)."""
        s = self.stat(row, col, metric)
        return None if s is None else s.mean

    def seed_counts(self) -> dict[tuple, int]:
        """{row: how many seeds its cells hold} (the most over its columns)."""
        out: dict[tuple, int] = {}
        for r in self.row_ids:
            out[r] = max((len(self.values(r, c, METRICS[0])) for c in self.col_ids), default=0)
        return out

    @property
    def row_ids(self) -> list[tuple]:
        return list(dict.fromkeys(tuple(r[k] for k in self.row_keys) for r in self.rows))

    @property
    def col_ids(self) -> list[tuple]:
        return list(dict.fromkeys(tuple(r[k] for k in self.col_keys) for r in self.rows))


def _csv_value(v: Any) -> Any:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    return v


def _read_json(path: str) -> dict[str, Any]:
    if not Path(path).exists():
        raise InputError(path, "missing metric file")
    return read_json(path, "metric file", expect=dict)


def build_table(spec: TableSpec | Mapping[str, Any], graph: ProvenanceGraph | None = None) -> Table:
    """Read every cell's metric file into the table's rows.

    Args:
        spec: the table (or its JSON form).
        graph: the cells' provenance (:func:`orbsfm.provenance.trace.trace`): the seed and code
            version of each trained run's row are read from it, the one walk of the chain
            serving both. Without it those columns stay empty.
    """
    spec = spec if isinstance(spec, TableSpec) else TableSpec.from_mapping(spec)
    row_keys, col_keys = spec.layout.rows, spec.layout.cols
    rows = []
    for cell in spec.cells:
        m = _read_json(cell["metrics"])
        missing = [k for k in (*METRICS, *TURNS) if k not in m]
        if missing:
            raise InputError(cell["metrics"], f"no {', '.join(missing)} "
                                              "(not written by orbsfm evaluate, or by an older one: re-run it)")
        row = {k: cell[k] for k in (*row_keys, *col_keys)}
        row.update({k: m[k] for k in (*METRICS, *TURNS)})
        facts = graph.facts(cell["metrics"]) if graph is not None and cell.get("kind", "model") == "model" else {}
        row.update(run=cell.get("run"), adapt_id=cell.get("adapt_id"), align=m.get("align"),
                   precision=m.get("precision"), frames_evaluated=m.get("frames"),
                   segment_lengths_m=" ".join(f"{v:g}" for v in m.get("segment_lengths_m", [])) or None,
                   seed=facts.get("seed", cell.get("seed")), code_version=facts.get("code_version"))
        # what the claims read (not CSV columns): the configured run, its adaptation and SOA steps
        row.update({k: cell.get(k) for k in ("base_run", "posenet", "adaptation", "soa_steps", "kind")})
        row["dynamic_split"] = m.get("dynamic_split")  # RPE with and without moving vehicles in view
        rows.append(row)
    return Table(spec.name, rows, row_keys, col_keys, dict(spec.protocol))


# ---- the paper's values
def paper_table(name: str, paper: Mapping[str, Any]) -> dict[tuple, dict[tuple, dict[str, float]]]:
    """{row id: {column id: {metric: value}}} of the paper's table (config/paper_tables.yaml)."""
    out: dict[tuple, dict[tuple, dict[str, float]]] = {}
    for entry in paper.get(name, []):
        rid = tuple(entry[k] for k in LAYOUTS[name].rows)
        cols = out.setdefault(rid, {})
        for metric in METRICS:
            for key, v in entry[metric].items():
                if isinstance(v, Mapping):  # table3: scene -> condition -> value
                    for cond, x in v.items():
                        cols.setdefault((key, cond), {})[metric] = x
                else:
                    cols.setdefault((key,), {})[metric] = v
    return out


def paper_counterparts(name: str, paper: Mapping[str, Any]) -> dict[str, str]:
    """{our method label: the paper's method name} from the paper rows' ``ours:`` (run/adaptation)."""
    out = {}
    for entry in paper.get(name, []):
        ours = entry.get("ours")
        if ours:
            run, adaptation = ours.split("/")
            out[method_label(run, adaptation)] = entry["method"]
    return out


# ---- Markdown in the paper's layout
def _fmt(v: float | None, digits: int = 3) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def best_beyond_spread(spreads: Mapping[Any, Spread]) -> Any | None:
    """The key of the lowest mean if it beats the next lowest by more than the larger of their two
    standard deviations (one candidate: that one), else None: a best within the spread is no best."""
    ranked = sorted(spreads, key=lambda k: spreads[k].mean)
    if not ranked:
        return None
    if len(ranked) == 1:
        return ranked[0]
    first, second = spreads[ranked[0]], spreads[ranked[1]]
    return ranked[0] if second.mean - first.mean > max(first.std, second.std) else None


def _grid(name: str, row_ids: Sequence[tuple], col_ids: Sequence[tuple], value, bold: bool, digits: int = 3,
          metrics: Mapping[str, str] = METRIC_NAMES, seeds: Mapping[tuple, int] | None = None) -> str:
    """One line per row and metric (``metrics``: key -> label), one column per column id.

    ``value(row, col, metric)`` gives a :class:`Spread`, a float, a text or None; ``bold`` marks the
    best of each column where it beats the next by more than the spread (:func:`best_beyond_spread`);
    ``seeds``: {row: n} adds "(n seeds)" to the row heads that have more than one.
    """
    layout = LAYOUTS[name]
    heads = list(layout.row_heads)
    lines = ["| " + " | ".join([*heads, "Metric", *(layout.col_header(c) for c in col_ids)]) + " |",
             "|" + "---|" * (len(heads) + 1 + len(col_ids))]

    def spread(v: Any) -> Spread | None:
        if isinstance(v, Spread):
            return v
        if isinstance(v, (int, float)) and not math.isnan(v):
            return Spread(float(v), 0.0, 1)
        return None

    best: dict[tuple, tuple] = {}
    if bold:
        for metric in metrics:
            for c in col_ids:
                found = {r: spread(value(r, c, metric)) for r in row_ids if r[0] not in REFERENCE_METHODS}
                winner = best_beyond_spread({r: v for r, v in found.items() if v is not None})
                if winner is not None:
                    best[(metric, c)] = winner
    for r in row_ids:
        for i, metric in enumerate(metrics):
            cells = []
            for c in col_ids:
                v = value(r, c, metric)
                text = v if isinstance(v, str) else (v.text(digits) if isinstance(v, Spread) else _fmt(v, digits))
                if best.get((metric, c)) == r:
                    text = f"**{text}**"
                cells.append(text)
            head = layout.row_header(r) if i == 0 else [""] * len(heads)
            if i == 0 and seeds and seeds.get(r, 1) > 1:
                head[0] += f" ({seeds[r]} seeds)"
            lines.append("| " + " | ".join([*head, metrics[metric], *cells]) + " |")
    return "\n".join(lines)


def _turn_text(table: Table, row: tuple, col: tuple) -> str:
    """``predicted / true`` total turn of one cell, degrees with a sign (+ = right); the predicted
    one as mean ± std over the seeds."""
    turn, true = table.stat(row, col, "turn_deg"), table.stat(row, col, "turn_gt_deg")
    if turn is None and true is None:
        return "n/a"

    def fmt(v: Spread | None) -> str:
        return "n/a" if v is None else v.text(1, sign=True)

    return f"{fmt(turn)} / {fmt(true and Spread(true.mean, 0.0, 1))}"


def _difference(table: Table, ptab: Mapping[tuple, Mapping[tuple, Mapping[str, float]]],
                paper: Mapping[str, Any]) -> list[str]:
    """The section "Ours minus the paper's": each of our rows less its counterpart in the paper's table."""
    name, rows, cols = table.name, table.row_ids, table.col_ids
    if not table.layout.by_method:  # rows are SOA settings: the paper's row of the same setting
        pairs = [(r, r) for r in rows if r in ptab]
    else:
        names = paper_counterparts(name, paper)
        pairs = [(r, (names[r[0]],)) for r in rows if r[0] in names and (names[r[0]],) in ptab]
    common = [c for c in cols if any(c in ptab[p] for _, p in pairs)]
    if not (pairs and common):
        return ["## Ours minus the paper's", "", "No cell of this table has a counterpart in the paper's.", ""]

    def diff(r, c, m, lookup=dict(pairs)):
        ours, theirs = table.cell(r, c, m), ptab[lookup[r]].get(c, {}).get(m)
        if ours is None or theirs is None:
            return "n/a"
        return f"{ours - theirs:+.2f}"

    label = "" if not table.layout.by_method else " (ours -> the paper's row: " + ", ".join(
        f"{r[0]} -> {p[0]}" for r, p in pairs) + ")"
    return ["## Ours minus the paper's" + label, "", _grid(name, [r for r, _ in pairs], common, diff, bold=False), ""]


def to_markdown(table: Table, paper: Mapping[str, Any] | None, synthetic: bool) -> str:
    """The table in the paper's layout (best in bold), each cell's total turn, the paper's values,
    and ours minus the paper's (not on synthetic data, whose routes are not the paper's)."""
    name = table.name
    rows, cols = table.row_ids, table.col_ids
    proto = table.rows[0] if table.rows else {}
    out = [f"# {table.layout.title} (orbsfm)", "",
           f"Protocol: alignment {proto.get('align')}, {proto.get('precision')} precision, "
           f"segments of {proto.get('segment_lengths_m')} m; "
           "ATE in m, Trans. err. in %, Rot. err. in deg/100m; best of each column in bold "
           "(the constant-velocity guess is a reference, never bold). "
           "Per-row frames, seed and code version are in the CSV; "
           f"the provenance of every row is in `{name}.provenance.json` (`orbsfm audit`).", ""]
    if synthetic:
        out += ["> **Synthetic data** (the embedded default world): sequences share only their names "
                "with the paper's, so the paper's values below are for reading beside only, and no "
                "difference from them is shown.", ""]
    seeds = table.seed_counts()
    if max(seeds.values(), default=1) > 1:
        out += ["Each cell is the mean ± standard deviation over the row's training seeds; a best is bold "
                "only where it beats the next by more than the larger of their two spreads.", ""]
    out += [_grid(name, rows, cols, table.stat, bold=True, seeds=seeds), ""]
    out += ["## Total turn (degrees, predicted / true)", "",
            "The sum of each step's yaw, positive turning right, over the evaluated frames "
            "(no alignment needed: relative rotations do not depend on it); "
            "a model can match the speed and miss the turn.", "",
            _grid(name, rows, cols, lambda r, c, m: _turn_text(table, r, c), bold=False,
                  metrics={"turn": "Turn (deg)"}, seeds=seeds), ""]
    if table.layout.by_method:
        out += claims_section(table)
    if paper:
        ptab = paper_table(name, paper)
        if ptab:
            pcols = list(dict.fromkeys(c for v in ptab.values() for c in v))
            out += ["## The paper's values", "",
                    _grid(name, list(ptab), pcols, lambda r, c, m: ptab[r].get(c, {}).get(m), bold=True, digits=2), ""]
            if synthetic:
                out += ["No difference between ours and the paper's is shown: the synthetic sequences share "
                        "only their names with KITTI's, and a difference between unrelated routes is not "
                        "a number to read.", ""]
            else:
                out += _difference(table, ptab, paper)
    return "\n".join(out)
