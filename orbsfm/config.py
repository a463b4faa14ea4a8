"""Configuration: load, validate against the workflow schema, explain errors.

Snakemake's own ``validate`` reports jsonschema's raw message without the key
path; users need to know *which* key is wrong, so the Snakefile calls
:func:`validate_config` instead (same schema file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from orbsfm.errors import ConfigError, InputError
from orbsfm.io.readers import read_yaml

# the networks of the authors' released checkpoints, the default of an `imported:` run
RELEASED_NETWORKS = {"posenet": "attention", "depth_encoder": 50}


def imported_networks(entry: Mapping[str, Any]) -> dict[str, Any]:
    """PoseNet and DepthNet encoder of an ``imported:`` entry, the released ones by default."""
    return {k: entry.get(k, v) for k, v in RELEASED_NETWORKS.items()}


SEED_SUFFIX = "-seed"  # models/attention-seed1/: run attention trained with seed 1


def seed_run_name(run: str, seed: int, own_seed: int) -> str:
    """The model folder of ``run`` trained with ``seed``: the run's own name for its own seed
    (``training.defaults.seed`` or its entry's), ``{run}-seed{n}`` for the others."""
    return run if seed == own_seed else f"{run}{SEED_SUFFIX}{seed}"


def training_runs(training: Mapping[str, Any] | None) -> dict[str, dict[str, Any]]:
    """{model folder: options mapping} of every training: each of ``training.runs`` (``defaults``
    updated by its entry) once per seed of ``training.seeds``, or once with its own seed."""
    if not training:
        return {}
    defaults = training.get("defaults", {})
    out: dict[str, dict[str, Any]] = {}
    for run, entry in training.get("runs", {}).items():
        opts = {**defaults, **entry}
        own = opts.get("seed", 0)
        for seed in training.get("seeds") or [own]:
            out[seed_run_name(run, seed, own)] = {**opts, "seed": seed}
    return out


def seed_runs(training: Mapping[str, Any] | None, run: str) -> list[tuple[str, int]]:
    """[(model folder, seed)] of one configured run, in ``training.seeds`` order; an ``imported:``
    run (not under ``training.runs``) is its own single folder, seed None."""
    runs = (training or {}).get("runs", {})
    if run not in runs:
        return [(run, None)]  # type: ignore[list-item]
    own = {**training.get("defaults", {}), **runs[run]}.get("seed", 0)  # type: ignore[union-attr]
    return [(seed_run_name(run, s, own), s) for s in (training.get("seeds") or [own])]  # type: ignore[union-attr]


SCHEMA_PATH = Path(__file__).resolve().parent.parent / "workflow" / "schemas" / "config.schema.yaml"

# Keys whose value names a folder or file that must exist before the run.
_ROOT_KEYS = (
    ("datasets", "kitti_raw", "root"),
    ("datasets", "kitti_odometry", "root"),
    ("datasets", "vkitti2", "root"),
)
_FILE_KEYS = (
    ("datasets", "kitti_raw", "test_scenes"),
    ("datasets", "kitti_raw", "static_frames"),
    ("datasets", "kitti_raw", "odometry_mapping"),
    ("tables", "paper"),
)


def load_yaml(path: str | Path) -> Any:
    try:
        return read_yaml(path, "config file")
    except InputError as e:
        raise ConfigError(str(e)) from None


def _key_path(parts: Any) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def _describe(error: Any) -> str:
    """One line per schema violation: the key path, then what is wrong."""
    where = _key_path(error.absolute_path)
    if error.validator == "additionalProperties":
        allowed = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(allowed))
        return f"{where}: unknown key(s) {', '.join(map(repr, extra))}; allowed: {', '.join(allowed)}"
    if error.validator == "required":
        return f"{where}: {error.message}"
    if error.validator == "type":
        return f"{where}: {error.instance!r} has the wrong type, expected {error.validator_value}"
    if error.validator == "enum":
        return f"{where}: {error.instance!r} is not one of {error.validator_value}"
    if error.validator == "oneOf":
        desc = error.schema.get("description", "see the schema")
        return f"{where}: {error.instance!r} is not valid ({desc})"
    return f"{where}: {error.message}"


def validate_config(
    config: Mapping[str, Any],
    *,
    schema_path: str | Path = SCHEMA_PATH,
    base_dir: str | Path = ".",
    check_paths: bool = True,
    source: str = "config",
) -> None:
    """Check ``config`` against the schema and that the folders it names exist.

    Roots inside the ``synthetic.root`` folder are exempt from the existence
    check: the workflow renders them. Raises :class:`ConfigError` listing every
    problem, each with its key path.
    """
    import jsonschema

    schema = load_yaml(schema_path)
    validator = jsonschema.Draft202012Validator(schema)
    problems = [_describe(e) for e in sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))]
    if not problems:
        problems = _cross_references(config)
    if not problems and check_paths:
        problems = _missing_paths(config, Path(base_dir))
    if problems:
        raise ConfigError(f"{source} is invalid:\n  - " + "\n  - ".join(problems))


def _get(config: Mapping[str, Any], keys: tuple[str, ...]) -> Any:
    node: Any = config
    for k in keys:
        if not isinstance(node, Mapping) or k not in node:
            return None
        node = node[k]
    return node


def _cross_references(config: Mapping[str, Any]) -> list[str]:
    """Names the tables and figures use must exist: runs, adaptation settings, sequences."""
    imported = _get(config, ("imported",)) or {}
    runs = {**(_get(config, ("training", "runs")) or {}),
            **{k: {"posenet": imported_networks(v)["posenet"]} for k, v in imported.items()}}
    defaults = _get(config, ("training", "defaults")) or {}
    settings = _get(config, ("adaptation",)) or {}
    problems = []

    def check_method(where: str, method: str) -> None:
        run, adaptation = method.split("/")
        if run not in runs:
            problems.append(f"{where}: {method!r} names run {run!r}, not one of training.runs {sorted(runs)}")
        if adaptation != "none" and adaptation not in settings:
            problems.append(f"{where}: {method!r} names adaptation {adaptation!r}, "
                            f"neither 'none' nor one of adaptation {sorted(settings)}")

    for table in ("table1", "table3"):
        for i, m in enumerate(_get(config, ("tables", table, "methods")) or []):
            check_method(f"tables.{table}.methods.{i}", m)
    t2 = _get(config, ("tables", "table2"))
    if t2:
        if t2["run"] not in runs:
            problems.append(f"tables.table2.run: {t2['run']!r} is not one of training.runs {sorted(runs)}")
        if t2["base"] not in settings:
            problems.append(f"tables.table2.base: {t2['base']!r} is not one of adaptation {sorted(settings)}")
        odo = _get(config, ("datasets", "kitti_odometry", "sequences")) or []
        for s in t2["sequences"]:
            if s not in odo:
                problems.append(f"tables.table2.sequences: {s!r} is not one of datasets.kitti_odometry.sequences {odo}")
    seeds = _get(config, ("training", "seeds")) or []
    if len(set(seeds)) != len(seeds):
        problems.append(f"training.seeds: {seeds} names a seed twice")
    for run in _get(config, ("training", "runs")) or {}:
        if seeds and SEED_SUFFIX in run:
            problems.append(f"training.runs.{run}: with training.seeds, {SEED_SUFFIX!r} in a run name is kept for "
                            "the seeds' model folders; rename the run")
    for run in set(imported) & set(_get(config, ("training", "runs")) or {}):
        problems.append(f"imported.{run}: also a training run (training.runs.{run}); one name, one source of weights")
    att = _get(config, ("figures", "attention"))
    if att:
        run = att["run"]
        posenet = {**defaults, **runs.get(run, {})}.get("posenet")
        if run not in runs:
            problems.append(f"figures.attention.run: {run!r} is not one of training.runs {sorted(runs)}")
        elif posenet != "attention":
            problems.append(f"figures.attention.run: run {run!r} has posenet {posenet!r}; the figure needs 'attention'")
    return problems


def _missing_paths(config: Mapping[str, Any], base: Path) -> list[str]:
    synthetic_root = _get(config, ("synthetic", "root"))
    synth = (base / synthetic_root).resolve() if synthetic_root else None
    problems = []
    for keys in _ROOT_KEYS:
        value = _get(config, keys)
        if value is None:
            continue
        path = (base / value).resolve()
        if synth is not None and (path == synth or synth in path.parents):
            continue  # rendered by the synth rules
        if not path.is_dir():
            problems.append(f"{'.'.join(keys)}: folder {value!r} does not exist")
    for keys in _FILE_KEYS:
        value = _get(config, keys)
        if value is not None and not (base / value).is_file():
            problems.append(f"{'.'.join(keys)}: file {value!r} does not exist")
    for run, entry in (_get(config, ("imported",)) or {}).items():
        for key in ("pose", "disp"):
            if not (base / entry[key]).is_file():
                problems.append(f"imported.{run}.{key}: file {entry[key]!r} does not exist")
    for label, folder in (_get(config, ("tables", "table1", "external")) or {}).items():
        if not (base / folder).is_dir():
            problems.append(f"tables.table1.external.{label}: folder {folder!r} does not exist")
    return problems
