"""One reader a kind of file: JSON, YAML, CSV and HDF5, each failing with an
:class:`~orbsfm.errors.InputError` that names the file and what is wrong with it.

The libraries' own errors say what broke but not where (``json`` gives a line
and column of no file; ``h5py`` "file signature not found"; ``csv`` nothing at
all for a short row). Every command reads its JSON, YAML, CSV and HDF5 files
through these, so a malformed one is one line naming it (``orbsfm`` exits 2).
Pose files (:mod:`orbsfm.io.poses`), zarr stores
(:func:`orbsfm.io.store.open_complete_group`), images (:mod:`orbsfm.io.images`)
and checkpoints (:func:`orbsfm.train.checkpoint.load_checkpoint`) have readers
of their own, with the same rule.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from orbsfm.errors import InputError


def read_text(path: str | Path, what: str = "file") -> str:
    """The UTF-8 text of ``path``; a missing, unreadable or binary file raises naming it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, f"{what} does not exist") from None
    except IsADirectoryError:
        raise InputError(path, f"{what} is a folder, not a file") from None
    except PermissionError:
        raise InputError(path, f"{what} cannot be read (permission denied)") from None
    except UnicodeDecodeError as e:
        raise InputError(path, f"{what} is not UTF-8 text (byte {e.start})") from None
    except OSError as e:
        raise InputError(path, f"{what} cannot be read ({e.strerror or e})") from None


def read_json(path: str | Path, what: str = "JSON file", *, expect: type | None = None,
              keys: Iterable[str] = ()) -> Any:
    """The parsed JSON of ``path``. ``expect`` (dict, list) checks the top level's type and
    ``keys`` the keys a dict must hold; a syntax error names the line and column."""
    import json

    path = Path(path)
    text = read_text(path, what)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(path, f"{what} is not valid JSON: {e.msg} (line {e.lineno}, column {e.colno})") from None
    return _check_shape(path, data, what, expect, keys)


def read_yaml(path: str | Path, what: str = "YAML file", *, expect: type | None = None,
              keys: Iterable[str] = ()) -> Any:
    """The parsed YAML of ``path`` (None for an empty file unless ``expect`` is given)."""
    import yaml

    path = Path(path)
    text = read_text(path, what)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(path, f"{what} is not valid YAML: {problem}{where}") from None
    return _check_shape(path, data, what, expect, keys)


def _check_shape(path: Path, data: Any, what: str, expect: type | None, keys: Iterable[str]) -> Any:
    if expect is not None and not isinstance(data, expect):
        names = {dict: "a mapping", list: "a list"}
        raise InputError(path, f"{what} holds {type(data).__name__ if data is not None else 'nothing'}, "
                               f"expected {names.get(expect, expect.__name__)}")
    missing = [k for k in keys if k not in data]
    if missing:
        raise InputError(path, f"{what} has no {', '.join(repr(k) for k in missing)}")
    return data


def read_csv(path: str | Path, what: str = "CSV file", *, columns: Iterable[str] = ()) -> list[dict[str, str]]:
    """The rows of a CSV file with a header, as dicts; a row with another number of fields
    than the header, or a header without one of ``columns``, raises naming the line."""
    path = Path(path)
    return parse_csv(read_text(path, what), path, what, columns=columns)


def parse_csv(text: str, path: str | Path, what: str = "CSV file", *, columns: Iterable[str] = ()
              ) -> list[dict[str, str]]:
    """:func:`read_csv` of ``text`` already read from ``path``."""
    import csv
    import io

    path = Path(path)
    try:
        reader = csv.reader(io.StringIO(text, newline=""))
        header = next(reader, None)
        if header is None:
            raise InputError(path, f"{what} is empty (no header)")
        missing = [c for c in columns if c not in header]
        if missing:
            raise InputError(path, f"{what}'s header has no {', '.join(repr(c) for c in missing)}")
        rows = []
        for fields in reader:
            if len(fields) != len(header):
                raise InputError(path, f"{what}, line {reader.line_num}: {len(fields)} fields where the header "
                                       f"has {len(header)}")
            rows.append(dict(zip(header, fields)))
    except csv.Error as e:
        raise InputError(path, f"{what} is not valid CSV: {e}") from None
    return rows


@contextlib.contextmanager
def open_hdf5(path: str | Path, what: str = "HDF5 file") -> Iterator[Any]:
    """``h5py.File(path, "r")``; a missing, truncated or foreign file raises naming it (h5py's
    own message says "file signature not found" with no name)."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise InputError(path, f"{what} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise InputError(path, f"{what} is not a readable HDF5 file ({_h5_reason(e)})") from None
    try:
        yield f
    except (OSError, KeyError, ValueError) as e:  # a damaged or missing dataset, found when read
        raise InputError(path, f"{what} cannot be read ({type(e).__name__}: {_h5_reason(e)})") from None
    finally:
        f.close()


def _h5_reason(e: Exception) -> str:
    text = str(e)
    return text.split("(", 1)[1].rstrip(")") if "(" in text and text.startswith("Unable") else text
