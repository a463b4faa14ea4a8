"""The knobs of selective online adaptation (no torch here: the workflow reads
them to name each setting's folder, ``adapt_id``). The algorithm is in
:mod:`orbsfm.adapt.soa`."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

from orbsfm.errors import InvalidValueError, dataclass_from_mapping
from orbsfm.models.loss_options import RELEASED_LOSS, LossOptions
from orbsfm.train.options import DEPTH_BATCHES, LossWeights

SELECTION_LOSSES = ("photometric+geometry", "photometric")
PAIRS = ("target_first", "consecutive")
ADAPT = ("all", "decoders", "except_encoders")
BATCHNORM = ("train", "eval")
RESET_OPTIMIZER = ("snippet", "sequence", "when_selective")
UNSELECTED_UPDATES = ("drop_last", "every_pass")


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
        loss: how that loss is computed (:class:`LossOptions`; the released code's
            SOA uses its training loss, ``RELEASED_LOSS``).
        depth_batches: the DepthNet on the snippet's frames as one batch
            (``snippet``) or one frame at a time, target first (``frame``, released).
        adapt: "all" parameters of both networks; "decoders", the parameters of the
            two decoders only (released ``--part``: encoders and cross-attention
            frozen); or "except_encoders" (decoders and cross-attention).
        reset_optimizer: a fresh Adam for every ``snippet``, one for the whole
            ``sequence``, or ``when_selective`` (released: a fresh Adam per snippet
            with selection, one for the sequence without).
        unselected_update: without selection, ``drop_last`` keeps the last pass's
            weights and pose (k steps between k + 1 passes), ``every_pass`` steps
            after every pass and takes the pose from one more look with the final
            weights (released ``--select-best 0``: k + 1 steps).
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
    loss: LossOptions = field(default_factory=LossOptions)
    depth_batches: str = "snippet"
    adapt: str = "all"
    reset_optimizer: str = "snippet"
    unselected_update: str = "drop_last"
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
                              ("pairs", PAIRS), ("depth_batches", DEPTH_BATCHES),
                              ("reset_optimizer", RESET_OPTIMIZER), ("unselected_update", UNSELECTED_UPDATES)):
            if getattr(self, name) not in allowed:
                raise InvalidValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> "SoaOptions":
        values = dict(values)
        if isinstance(values.get("reset_optimizer"), bool):  # settings written when it was a yes / no
            values["reset_optimizer"] = "snippet" if values["reset_optimizer"] else "sequence"
        return dataclass_from_mapping(cls, values, "adaptation option", {"weights": LossWeights, "loss": LossOptions})

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def adapt_id(self) -> str:
        """Short hash of every option: the folder name under predictions/{run}/."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        return "soa-" + hashlib.sha1(blob).hexdigest()[:10]


# How the released test_vo_online.py runs SOA where the paper's text is silent: its training
# loss, the DispNet one frame at a time, and without selection one Adam for the sequence
# with a step after every pass. config/kitti.yaml's settings hold these.
RELEASED_SOA_LOOP: dict[str, Any] = {
    "loss": RELEASED_LOSS, "depth_batches": "frame", "reset_optimizer": "when_selective",
    "unselected_update": "every_pass",
}
# scripts/test_kitti_vo_online.sh: --epochs 2 (look, step, look again), photometric selection
RELEASED_SOA = SoaOptions(iterations=1, selection_loss="photometric", **RELEASED_SOA_LOOP)
