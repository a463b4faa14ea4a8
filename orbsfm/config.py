"""Configuration: load, validate against the workflow schema, explain errors.

Snakemake's own ``validate`` reports jsonschema's raw message without the key
path; users need to know *which* key is wrong, so the Snakefile calls
:func:`validate_config` instead (same schema file).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from orbsfm.errors import ConfigError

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
)


def load_yaml(path: str | Path) -> Any:
    import yaml

    path = Path(path)
    try:
        with path.open() as f:
            return yaml.safe_load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file does not exist") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from None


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
    return problems
