"""The knobs of selective online adaptation (no torch here: the workflow reads
them to name each setting's folder, ``adapt_id``). The algorithm is in
:mod:`orbsfm.adapt.soa`."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

from orbsfm.errors import InvalidValueError, dataclass_from_mapping
from orbsfm.train.options import LossWeights

SELECTION_LOSSES = ("photometric+geometry", "photometric")
PAIRS = ("target_first", "consecutive")
ADAPT = ("all", "decoders")
BATCHNORM = ("train", "eval")


@dataclass(frozen=True)
class SoaOptions:
    """Knobs of selective online adaptation; defaults follow the paper.

    Attributes:
        snippet_length: frames per snippet, target first (paper Table II: 3 or 5).
        iterations: Adam steps per snippet, k (k + 1 passes; 0 = no update,
            just the trained weights looking; released code: 1).
        selective: keep the weights with the lowest selection loss (else the last).
        lr: Adam learning rate.
        selection_loss: "photometric+geometry" (paper, geometry weighted by
            ``selection_geometry_weight``) or "photometric" (released code).
        selection_geometry_weight: alpha of Algorithm 1.
        weights: loss weights of the update step (the training loss).
        adapt: "all" parameters of both networks, or "decoders" only.
        reset_optimizer: a fresh Adam for every snippet (released) or one for the sequence.
        batchnorm: "train" (released: statistics of the snippet) or "eval" (frozen).
        pairs: which frame pairs of a snippet are warped: "target_first" (released:
            frame 0 against every other) or "consecutive" ((0, 1), (1, 2), ...:
            one reading of the paper's "each pair of frames"). Identical for L = 2.

    Losses are sums over pairs and directions, as in training; the paper's
    "average" differs by a constant factor, which neither the selection nor
    Adam's step sees.
    """

    snippet_length: int = 3
    iterations: int = 2
    selective: bool = True
    lr: float = 1e-4
    selection_loss: str = "photometric+geometry"
    selection_geometry_weight: float = 0.5
    weights: LossWeights = field(default_factory=LossWeights)
    adapt: str = "all"
    reset_optimizer: bool = True
    batchnorm: str = "train"
    pairs: str = "target_first"

    def __post_init__(self) -> None:
        if not self.lr > 0:
            raise InvalidValueError(f"lr must be positive, got {self.lr}")
        if self.snippet_length < 2:
            raise InvalidValueError(f"snippet_length must be >= 2, got {self.snippet_length}")
        if self.iterations < 0:
            raise InvalidValueError(f"iterations must be >= 0, got {self.iterations}")
        for name, allowed in (("selection_loss", SELECTION_LOSSES), ("adapt", ADAPT), ("batchnorm", BATCHNORM),
                              ("pairs", PAIRS)):
            if getattr(self, name) not in allowed:
                raise InvalidValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "SoaOptions":
        return dataclass_from_mapping(cls, values, "adaptation option", {"weights": LossWeights})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def adapt_id(self) -> str:
        """Short hash of every option: the folder name under predictions/{run}/."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        return "soa-" + hashlib.sha1(blob).hexdigest()[:10]
