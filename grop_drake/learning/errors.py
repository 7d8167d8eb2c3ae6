"""The learning package's errors (importable without torch, so CLIs can name them cheaply)."""

from __future__ import annotations

from grop_drake.errors import UserError

__all__ = ["CheckpointError", "TrainingError"]


class CheckpointError(UserError, RuntimeError):
    """A checkpoint that cannot be loaded; the message names the file and the problem."""


class TrainingError(UserError, ValueError):
    """Training cannot start with this data and configuration (the message says why)."""
