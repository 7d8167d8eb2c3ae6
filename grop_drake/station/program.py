"""What the closed-loop executor runs: a plan as a sequence of steps, not of commands.

An :class:`ExecutionProgram` holds, per action pair, *where* to go and *what* to do there --
the goal, the target, which object, the landing-noise seed -- and nothing that depends on where
the robot will really be: the executor plans each drive from the observed base pose and each
unload from where the base stopped. :meth:`ExecutionProgram.from_plan` reads GROP's plan (a
``GropResult``, a ``TaskMotionPlan`` or a ``ScoredPlan``); pair ``i`` uses the seed ``(seed, i)``
as :func:`~grop_drake.planning.execution.execute_plan` does, so the landing-noise draw of an
unload is the kinematic execution's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from grop_drake.planning.plans import GropResult, ScoredPlan, TaskMotionPlan
from grop_drake.task_planning import Load

__all__ = ["ExecutionProgram", "ProgramStep"]


@dataclass(frozen=True, eq=False)
class ProgramStep:
    """One action pair to execute.

    Attributes:
        kind: ``load`` or ``unload``.
        goal: The navigation goal [x, y, theta] (None: the plan has none).
        seed: The pair's seed (its landing-noise draw, then the motion planner's).
        target_name / target: The unload's target (None for loads).
        drive: Drive to the goal (False: the base already stands where the pair starts --
            the unload-only physics trial, whose drive is checked kinematically).
        noisy: The base lands at the goal plus the scenario's landing noise (unloads).
        stay: The pair's navigation is ``stay`` (no motion).
        hold_time: How long the pair's manipulation takes when it is not simulated (loads:
            the plan's load cost, s).
    """

    kind: str
    goal: np.ndarray | None
    seed: tuple[int, ...]
    target_name: str | None = None
    target: np.ndarray | None = None
    drive: bool = True
    noisy: bool = True
    stay: bool = False
    hold_time: float = 0.0

    @property
    def is_unload(self) -> bool:
        return self.kind == "unload"


@dataclass(frozen=True, eq=False)
class ExecutionProgram:
    """The steps of one plan and how the episode starts.

    Attributes:
        steps: In order.
        held_at_start: The object in the gripper at t = 0 (None: all on the loading table).
        executable: False when the plan has no motion plan (a pair without a reachable goal,
            U = -inf): nothing moves and every unload is ``not_attempted`` (``not_executed``).
        retract: Retract the arm after each release (False: stop at the release; the
            unload-only trial, whose retraction is the reversed, checked path).
    """

    steps: tuple[ProgramStep, ...]
    held_at_start: int | None = None
    executable: bool = True
    retract: bool = True

    @property
    def unloads(self) -> tuple[ProgramStep, ...]:
        return tuple(s for s in self.steps if s.is_unload)

    @staticmethod
    def from_plan(plan, seed: int = 0, *, held_at_start: int | None = None) -> ExecutionProgram:
        """The program of ``plan`` (its p* for a GropResult)."""
        if isinstance(plan, ExecutionProgram):
            return plan
        if isinstance(plan, GropResult):
            scored = plan.best.scored
        elif isinstance(plan, TaskMotionPlan):
            scored = plan.scored
        elif isinstance(plan, ScoredPlan):
            scored = plan
        else:
            raise TypeError(f"plan: expected a GropResult, TaskMotionPlan, ScoredPlan or "
                            f"ExecutionProgram, got {type(plan).__name__}")
        steps = []
        for i, ps in enumerate(scored.pairs):
            goal = None if ps.goal is None else np.asarray(ps.goal, dtype=float)
            common = dict(goal=goal, seed=(int(seed), i), stay=ps.pair.navigate.is_stay)
            if isinstance(ps.pair.manipulate, Load):
                steps.append(ProgramStep("load", **common, noisy=False,
                                         hold_time=float(ps.manip_cost)))
            else:
                steps.append(ProgramStep("unload", **common,
                                         target_name=ps.pair.manipulate.target,
                                         target=np.asarray(ps.target, dtype=float)))
        return ExecutionProgram(tuple(steps), held_at_start, math.isfinite(scored.C))

    @staticmethod
    def single_unload(target, goal, seed, *, target_name: str = "y", drive: bool = True,
                     retract: bool = False) -> ExecutionProgram:
        """One unload with the object in the gripper at t = 0 (a physics trial)."""
        seed = tuple(int(v) for v in seed) if isinstance(seed, tuple | list) else (int(seed),)
        step = ProgramStep("unload", np.asarray(goal, dtype=float), seed, target_name,
                           np.asarray(target, dtype=float), drive=drive)
        return ExecutionProgram((step,), held_at_start=0, retract=retract)
