"""The learning package's errors (importable without torch, so CLIs can name them cheaply)."""

from __future__ import annotations

__all__ = ["CheckpointError", "TrainingError"]


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be loaded; the message names the file and the problem."""


class TrainingError(ValueError):
    """Training cannot start with this data and configuration (the message says why)."""
