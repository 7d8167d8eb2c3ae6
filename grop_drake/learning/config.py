"""Typed configurations of the feasibility network Psi and its training."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

__all__ = ["ModelConfig", "TrainConfig", "config_from_dict", "default_model_config"]

#: Largest base width, conv6/7 width and input side a ModelConfig may ask for.
MAX_WIDTH = 1024
MAX_FC_CHANNELS = 8192
MAX_INPUT_SIZE = 4096


@dataclass(frozen=True)
class ModelConfig:
    """Architecture of Psi (see :mod:`grop_drake.learning.models` for the registry).

    Attributes:
        name: Registered model name (``fcn_small`` or ``fcn_vgg16``).
        width: Base channel count (``fcn_small``: first stage; ``fcn_vgg16``: conv1, 64 in
            VGG16, later blocks are 2x/4x/8x/8x).
        coord_channels: Append two constant channels of normalised pixel coordinates in
            [-1, 1] (CoordConv): the target is always at the image centre, so position matters.
        norm: ``"batch"``, ``"group"`` or ``"none"`` normalisation after each conv.
        fc_channels: ``fcn_vgg16`` only: channels of conv6/conv7 (4096 in FCN-VGG16).
        dropout: ``fcn_vgg16`` only: dropout after conv6/conv7 (0.5 in FCN).
        input_height: Image height H (rows, along world x) the model is built for.
        input_width: Image width W (columns, across world y).
    """

    name: str = "fcn_small"
    width: int = 16
    coord_channels: bool = True
    norm: str = "batch"
    fc_channels: int = 4096
    dropout: float = 0.5
    input_height: int = 32
    input_width: int = 64

    def __post_init__(self) -> None:
        # Bounds before anything is allocated: a checkpoint is user input, and a claimed width
        # of 1e6 would otherwise try to allocate terabytes.
        for name, value, hi in (("width", self.width, MAX_WIDTH),
                                ("fc_channels", self.fc_channels, MAX_FC_CHANNELS),
                                ("input_height", self.input_height, MAX_INPUT_SIZE),
                                ("input_width", self.input_width, MAX_INPUT_SIZE)):
            if not (isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= hi):
                raise ValueError(f"ModelConfig.{name} must be an integer in [1, {hi}], got "
                                 f"{value!r}")
        if self.width < 1:
            raise ValueError(f"ModelConfig.width must be >= 1, got {self.width}")
        if self.norm not in ("batch", "group", "none"):
            raise ValueError(f"ModelConfig.norm must be batch|group|none, got {self.norm!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"ModelConfig.dropout must be in [0, 1), got {self.dropout}")
        if self.input_height < 1 or self.input_width < 1 or self.fc_channels < 1:
            raise ValueError(f"ModelConfig sizes must be positive: {self}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON- and ``weights_only``-safe)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelConfig:
        """Inverse of :meth:`to_dict`; raises ValueError naming unknown keys."""
        return config_from_dict(cls, data)


def default_model_config(name: str, **overrides: Any) -> ModelConfig:
    """The default configuration of a registered model, with ``overrides`` applied.

    ``fcn_small``: width 16, batch norm, CoordConv. ``fcn_vgg16``: the FCN-VGG16 sizes
    (width 64, conv6/7 with 4096 channels, dropout 0.5, no normalisation -- pass
    ``norm="batch"`` for the VGG16-BN variant, which trains far more easily from scratch).
    """
    base: dict[str, Any] = {"name": name}
    if name == "fcn_vgg16":
        base.update(width=64, norm="none", fc_channels=4096, dropout=0.5, coord_channels=True)
    base.update(overrides)
    return ModelConfig(**base)


@dataclass(frozen=True)
class TrainConfig:
    """Training hyper-parameters (paper: batch 4, lr 1e-3) and the environment split.

    Attributes:
        batch_size: Mini-batch size.
        lr: Adam learning rate.
        weight_decay: Adam (L2) weight decay.
        epochs: Maximum number of epochs.
        patience: Early stopping: stop after this many epochs without a validation-loss
            improvement of more than ``min_delta``.
        min_delta: Minimum validation-loss decrease that counts as an improvement.
        seed: Seeds the split, the initialisation, the shuffling and the augmentation.
        val_fraction: Fraction of *environments* held out for validation.
        test_fraction: Fraction of *environments* held out for testing.
        dense_weight: Weight of the dense term: BCE at the pixels inside the label grid that
            no cell sample reads, against the grid's bilinear interpolation (fills the gaps
            between cell rows, which the cell term alone leaves unconstrained); 0: off.
        outside_weight: Weight of the prior that pixels outside the label grid are infeasible
            (BCE towards 0; the grid is taken to cover the reachable region); 0: off.
        flip_rows: Augment with a flip along the table axis (image rows with label rows).
        flip_cols: Augment with a flip across the table (image columns with label columns).
        num_threads: torch intra-op threads during training (fixed for determinism). One by
            default: with two threads on a busy 2-core machine an epoch of the 1,000-task set
            took ~3 min instead of ~7 s (thread oversubscription, measured).
        deterministic: Call ``torch.use_deterministic_algorithms(True)`` while training.
        max_train_seconds: Stop after the epoch that exceeds this wall time (None: no limit).
    """

    batch_size: int = 4
    lr: float = 1e-3
    weight_decay: float = 0.0
    epochs: int = 40
    patience: int = 8
    min_delta: float = 1e-4
    seed: int = 0
    val_fraction: float = 0.15
    test_fraction: float = 0.15
    dense_weight: float = 0.1
    outside_weight: float = 0.1
    flip_rows: bool = True
    flip_cols: bool = False
    num_threads: int = 1
    deterministic: bool = True
    max_train_seconds: float | None = None

    def __post_init__(self) -> None:
        if self.batch_size < 1 or self.epochs < 0 or self.patience < 1 or self.num_threads < 1:
            raise ValueError(f"TrainConfig: batch_size, patience, num_threads >= 1 and "
                             f"epochs >= 0 required: {self}")
        if self.dense_weight < 0 or self.outside_weight < 0:
            raise ValueError("TrainConfig: dense_weight and outside_weight must be >= 0")
        if not self.lr > 0:
            raise ValueError(f"TrainConfig.lr must be > 0, got {self.lr}")
        if (self.val_fraction < 0 or self.test_fraction < 0
                or self.val_fraction + self.test_fraction >= 1):
            raise ValueError("TrainConfig: need val_fraction, test_fraction >= 0 with sum < 1")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON- and ``weights_only``-safe)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        """Inverse of :meth:`to_dict`; raises ValueError naming unknown keys."""
        return config_from_dict(cls, data)


def config_from_dict(cls: type, data: dict[str, Any]):
    """Builds dataclass ``cls`` from ``data``, rejecting unknown keys by name."""
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__}: expected a dict, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown keys {unknown}")
    return cls(**data)
