"""ORB parameters and their short hash, ``orb_id`` (pure: no OpenCV import,
so the Snakefile can compute paths)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from typing import Any, Mapping

from orbsfm.errors import InvalidValueError, check_known_fields

GRAY_MODES = ("rgb", "bgr")  # bgr: the released code's quirk, an RGB array converted as if BGR
SCORE_TYPES = ("harris", "fast")


@dataclass(frozen=True)
class OrbParams:
    """Every setting that changes what ORB returns. Defaults = the paper and the
    released code: 1000 features, scale factor 2, Harris score, OpenCV's other
    defaults. ``gray`` is how an RGB frame becomes the gray image ORB sees."""

    nfeatures: int = 1000
    scale_factor: float = 2.0
    nlevels: int = 8
    edge_threshold: int = 31
    first_level: int = 0
    wta_k: int = 2
    score_type: str = "harris"
    patch_size: int = 31
    fast_threshold: int = 20
    gray: str = "rgb"

    def __post_init__(self) -> None:
        if self.gray not in GRAY_MODES:
            raise InvalidValueError(f"gray must be one of {GRAY_MODES}, got {self.gray!r}")
        if self.score_type not in SCORE_TYPES:
            raise InvalidValueError(f"score_type must be one of {SCORE_TYPES}, got {self.score_type!r}")
        if self.wta_k != 2:
            raise InvalidValueError("wta_k must be 2: the 33-channel tensor holds 32 descriptor bytes of 8 bits")
        if self.nfeatures < 1 or self.nlevels < 1 or self.scale_factor <= 1.0:
            raise InvalidValueError(f"invalid ORB parameters: {self}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "OrbParams":
        check_known_fields(cls, dict(values), "ORB parameter")
        return cls(**values)

    def canonical(self) -> str:
        """The JSON the hash is taken of: sorted keys, floats as floats."""
        d = asdict(self)
        d["scale_factor"] = float(d["scale_factor"])
        return json.dumps(d, sort_keys=True, separators=(",", ":"))


def orb_id(params: OrbParams) -> str:
    """10 hex digits of the SHA-1 of every ORB parameter: a new folder for each
    parameter set, the same folder for the same set on any machine."""
    return hashlib.sha1(params.canonical().encode()).hexdigest()[:10]
