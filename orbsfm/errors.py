"""The project's exceptions: one base class, messages that name the file."""

from __future__ import annotations

from pathlib import Path


class OrbsfmError(Exception):
    """Base class of every error orbsfm raises on purpose."""


class InputError(OrbsfmError):
    """An input file or folder is missing, unreadable or malformed.

    The message always starts with the offending path, then what is wrong.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class OutputError(OrbsfmError):
    """An output cannot be written: the device is full, the folder read-only.

    The message starts with the output's path, then what is wrong and what was
    left (the previous output, or nothing).
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{path}: {problem}")


class ConfigError(OrbsfmError):
    """The configuration does not match the schema or names missing folders."""


class InvalidValueError(OrbsfmError, ValueError):
    """A value fails a deliberate check: an option, an argument, an array's shape.

    The message names the option or argument, then what is wrong. A
    ``ValueError`` too, so callers of the library may catch either.
    """


class InvalidKeyError(OrbsfmError, KeyError):
    """A state dict or mapping has a key that the check does not know (a ``KeyError`` too)."""

    def __str__(self) -> str:  # KeyError quotes its message; this is a sentence
        return str(self.args[0]) if self.args else ""


class NonFiniteError(OrbsfmError, FloatingPointError):
    """A loss or estimate became NaN or infinite (a ``FloatingPointError`` too)."""


class IncompleteWriteError(OrbsfmError, RuntimeError):
    """A writer was closed before every frame was written; the message names the store."""


def check_known_fields(cls: type, values: "dict", what: str) -> None:
    """Raise ValueError naming keys of ``values`` that are not fields of dataclass ``cls``."""
    from dataclasses import fields

    unknown = set(values) - {f.name for f in fields(cls)}
    if unknown:
        raise InvalidValueError(f"unknown {what}(s): {sorted(unknown)}")


def dataclass_from_mapping(cls: type, values: "dict", what: str, nested: "dict[str, type] | None" = None):
    """``cls(**values)`` after checking the keys, building the ``nested`` dataclass fields from mappings."""
    from collections.abc import Mapping

    values = dict(values)
    check_known_fields(cls, values, what)
    for name, sub in (nested or {}).items():
        if isinstance(values.get(name), Mapping):  # a nested class with its own key check uses it
            values[name] = sub.from_mapping(values[name]) if hasattr(sub, "from_mapping") else sub(**values[name])
    return cls(**values)


def describe(e: BaseException, limit: int = 160) -> str:
    """``"Type: first line of the message"`` of a library's exception, at most ``limit``
    characters: what goes in brackets after an :class:`InputError`'s own words (torch's
    unpickling errors run to twenty lines)."""
    lines = [line.strip() for line in str(e).splitlines() if line.strip()]
    text = f"{type(e).__name__}: {lines[0]}" if lines else type(e).__name__
    return text if len(text) <= limit else text[: limit - 3].rstrip() + "..."
