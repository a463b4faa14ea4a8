"""What the subcommands share: checks of command-line values that argparse cannot make, each
naming its option, and the progress bar of every long command."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

from orbsfm.errors import InvalidValueError

T = TypeVar("T")


def json_option(text: str, option: str) -> Any:
    """``json.loads(text)``; a syntax error names ``option``."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InvalidValueError(f"{option}: not JSON ({e})") from None


def options_from(text: str, option: str, build: Callable[[Any], T]) -> T:
    """``build(json_option(text))`` (a ``from_mapping``); its check's message is prefixed with ``option``."""
    values = json_option(text, option)
    try:
        return build(values)
    except (InvalidValueError, TypeError) as e:
        raise InvalidValueError(f"{option}: {e}") from None


def positive(values: float | Iterable[float], option: str) -> None:
    """Every value > 0, or an error naming ``option``."""
    seq = list(values) if isinstance(values, Iterable) else [values]
    if not all(v > 0 for v in seq):
        raise InvalidValueError(f"{option} must be positive, got {' '.join(str(v) for v in seq)}")


def progress_bar(total: int, desc: str, quiet: bool = False, unit: str = "frame"):
    """A tqdm bar over ``total`` items, refreshed at most once a second; ``quiet`` hides it."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, disable=quiet, mininterval=1.0)
