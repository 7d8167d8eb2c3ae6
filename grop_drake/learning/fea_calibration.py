"""A checkpoint's task-level Fea^t calibrations, found for the world a planner works in.

The calibrations of a checkpoint live beside it
(:attr:`~grop_drake.learning.checkpoint.CheckpointRef.fea_calibration_path`,
``fcn_small.fea_calibration.json`` for the shipped one), one entry per (world, goal rule). A
calibration belongs to (checkpoint, scenario family): the file records the checkpoint's
sha256, every entry the :func:`world_sha256` of the scenario it was fitted in -- the
scenario's fingerprint with the sections that change no trial's outcome and no Fea^t at
their defaults (the navigation velocity, the baselines' "close" radius, the simulated
station), so an R or velocity sweep keeps its calibration while a change of the noise, the
chairs, the targets or the clutter (another family) has none.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from pathlib import Path

from grop_drake.feasibility.calibration import (
    FeaCalibration,
    FeaCalibrationError,
    FeaCalibrationFile,
)
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.world.scenario import Scenario
from grop_drake.world.scenario_io import dump_scenario, outcome_world

__all__ = ["CheckpointCalibrations", "truth_of", "world_sha256"]


def world_sha256(scenario: Scenario, truth: str = "kinematic") -> str:
    """The scenario family a calibration belongs to, under the judge whose truth it maps
    Fea^t onto: the sha256 of the scenario's YAML with ``navigation.velocity``, ``baselines``
    and ``simulation`` at their defaults, followed (for any ``truth`` but ``kinematic``, whose
    digests predate the judge switch) by ``judge: <truth>``. A calibration fitted against
    physics is never applied to a kinematic run, nor the reverse.

    Args:
        scenario: The world.
        truth: ``kinematic`` or ``physics`` (the judge ``both`` is physics deciding).
    """
    text = dump_scenario(outcome_world(scenario))
    if truth not in ("kinematic", "physics"):
        raise ValueError(f"truth must be 'kinematic' or 'physics', got {truth!r}")
    if truth != "kinematic":
        text += f"judge: {truth}\n"
    return hashlib.sha256(text.encode()).hexdigest()


def truth_of(judge_name: str) -> str:
    """The truth a judge's verdicts are: ``both`` is physics deciding."""
    return "kinematic" if judge_name == "kinematic" else "physics"


@dataclass(frozen=True, eq=False)
class CheckpointCalibrations:
    """The calibrations of ``checkpoint`` in ``scenario``'s world, read on first use (a
    planner that does not calibrate never opens the file).

    Attributes:
        checkpoint: The checkpoint.
        scenario: The world the planner works in.
        truth: The judge whose truth the calibrations map onto (:func:`world_sha256`).
    """

    checkpoint: CheckpointRef
    scenario: Scenario
    truth: str = "kinematic"

    @property
    def path(self) -> Path:
        return self.checkpoint.fea_calibration_path

    @functools.cached_property
    def world_sha256(self) -> str:
        return world_sha256(self.scenario, self.truth)

    @functools.cached_property
    def file(self) -> FeaCalibrationFile | None:
        """The checkpoint's calibration file (None: it has none).

        Raises:
            FeaCalibrationError: a malformed file, or one fitted for another checkpoint.
        """
        if not self.path.is_file():
            return None
        data = FeaCalibrationFile.load(self.path)
        if data.checkpoint_sha256 != self.checkpoint.sha256:
            raise FeaCalibrationError(
                f"{self.path}: calibrates checkpoint sha256 {data.checkpoint_sha256[:12]}..., "
                f"not {self.checkpoint.path.name} ({self.checkpoint.sha256[:12]}...): refit it "
                f"(BUILD-notes.md, 'An F that U can trust') or remove it")
        return data

    @property
    def sha256(self) -> str | None:
        """The digest of the calibration file's bytes (None: no file): a study that plans
        with calibrated Fea^t records it in its identity (a refit is another run)."""
        if not self.path.is_file():
            return None
        return hashlib.sha256(self.path.read_bytes()).hexdigest()

    def find(self, goal_rule: str) -> FeaCalibration | None:
        """The entry for ``goal_rule`` in this world, or None."""
        return self.file.find(self.world_sha256, goal_rule) if self.file is not None else None

    def get(self, goal_rule: str) -> FeaCalibration:
        """The entry for ``goal_rule`` in this world.

        Raises:
            FeaCalibrationError: none (the message says what the file holds and how to fit
                one).
        """
        hit = self.find(goal_rule)
        if hit is not None:
            return hit
        held = ([f"{e.goal_rule} in world {e.world_sha256[:12]}..." for e in self.file.entries]
                if self.file is not None else [])
        raise FeaCalibrationError(
            f"no Fea^t calibration of {self.checkpoint.path.name} for goal rule {goal_rule} in "
            f"this world ({self.world_sha256[:12]}...); {self.path.name} "
            + (f"holds: {'; '.join(held)}" if held else "does not exist")
            + ". Fit one on calibration seeds: python -m experiments.goal_rivals --mode "
              "calibrate_fea (BUILD-notes.md, 'An F that U can trust')")
