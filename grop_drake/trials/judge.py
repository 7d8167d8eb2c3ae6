"""Who decides whether an attempt succeeded: the judge every scoring path takes.

A *judge* answers one attempt -- ``(world, target y, goal x, seed)``, optionally from a start
pose -- with a :class:`~grop_drake.trials.trial.TrialOutcome`. Dataset labels, Monte-Carlo
ground truth and plan execution all score attempts through one, so the same code runs under
either judge:

* :data:`KINEMATIC` (this module): :func:`~grop_drake.trials.trial.run_trial`, the kinematic
  model (closed-form IK, collision checks, the motion planner, the landing-noise draw);
* ``physics`` and ``both`` (:class:`grop_drake.station.physics.PhysicsJudge`): the attempt
  run in the simulated station, which judges the object and the robot's contacts. ``both``
  also keeps the kinematic verdict of the same attempt (same seed, same draw) in
  :attr:`~grop_drake.trials.trial.TrialOutcome.kinematic_success`, for agreement tables.

A judge is a small frozen value: it pickles into work units, and a worker builds what it
needs once per world (the physics judge keeps its station in
:attr:`~grop_drake.trials.trial.TrialWorld.companions`). Higher floors pick a judge by name
(:func:`grop_drake.station.physics.make_judge`); this floor knows only the protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from grop_drake.trials.trial import TrialOutcome, TrialWorld, cached_trial, run_trial

__all__ = ["JUDGE_NAMES", "KINEMATIC", "Judge", "KinematicJudge"]

#: The judges' names, as command lines, manifests and records spell them.
JUDGE_NAMES = ("kinematic", "physics", "both")


class Judge(Protocol):
    """What scores an attempt (see the module docstring).

    Attributes:
        name: One of :data:`JUDGE_NAMES`; recorded in every manifest and record.
        reports_kinematic: Outcomes carry the kinematic verdict of the same attempt.
    """

    name: str
    reports_kinematic: bool

    def trial(self, world: TrialWorld, target: np.ndarray, goal: np.ndarray, seed, *,
              start: np.ndarray | None = None, record_path: bool = False,
              memo: bool = False) -> TrialOutcome:
        """One attempt in ``world``'s environment (``memo``: reuse an identical attempt's
        outcome, :func:`~grop_drake.trials.trial.cached_trial`)."""
        ...

    def manifest(self) -> dict:
        """What a manifest or a study identity records of this judge."""
        ...


@dataclass(frozen=True)
class KinematicJudge:
    """The kinematic trial model as the judge (:func:`~grop_drake.trials.trial.run_trial`)."""

    name: str = "kinematic"
    reports_kinematic: bool = False

    def trial(self, world: TrialWorld, target: np.ndarray, goal: np.ndarray, seed, *,
              start: np.ndarray | None = None, record_path: bool = False,
              memo: bool = False) -> TrialOutcome:
        if memo:
            return cached_trial(world, target, goal, seed, start=start,
                                record_path=record_path)
        return run_trial(world, target, goal, seed, start=start, record_path=record_path)

    def manifest(self) -> dict:
        return {"judge": self.name}


#: The default judge.
KINEMATIC = KinematicJudge()
