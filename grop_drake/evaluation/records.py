"""The typed records a study stores: one :class:`RunRecord` per (task, method configuration)
and one :class:`DifficultyRecord` per task.

Both are plain data with ``to_json()`` / ``from_json()``; the result store keeps their JSON
(``records.jsonl``) and every aggregate is a function of these records only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = ["DifficultyRecord", "RunRecord", "rounded"]


def rounded(x: float | None, nd: int = 6) -> float | None:
    """A float for records, rounded (None for None and non-finite values)."""
    if x is None:
        return None
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


@dataclass(frozen=True)
class RunRecord:
    """What one method did on one task.

    Attributes:
        task: Task index within the study.
        env_index: Evaluation environment index.
        method: The method's name.
        velocity: Base speed (m/s) of the cost model and of the execution time.
        R: Success bonus the planner used.
        completion_rate: Seats set / seats.
        seats_set: Number of seats set.
        time_s: Execution time (s): driven distance / velocity + arm time.
        nav_distance_m: Driven distance (m).
        arm_time_s: Arm time (s).
        sides: Target -> chosen side (the last attempt's for closed-loop methods).
        order: Unload order (target names).
        F: p*'s predicted feasibility (None when not finite).
        C: p*'s predicted cost (None when not finite).
        U: p*'s predicted utility (None when not finite).
        unload_fea: Target -> the Fea^t the planner used for its (last) unload.
        side_feasibility: Target -> side -> Fea^t (methods that use an FCN or oracle Psi).
        side_distance_m: Target -> side -> geodesic distance start -> the side's goal.
        far_sides: How many unloads went to the side whose goal is the longer drive.
        seats: Target -> whether its seat is set.
        reasons: Target -> outcome of the last attempt (``ok``, ``base_collision``, ...).
        replans: Planning rounds (1 for open-loop methods).
        attempts: ``[target, side, success]`` per unload attempt, in order.
        planning_s: Wall time of planning (not part of aggregates).
        gt_goal_fea: Mean ground-truth success probability at the commanded unload goals.
        gt_side_fea: Mean ground-truth Fea^t of the chosen (target, side) pairs.
        judge: Who decided the attempts (:mod:`grop_drake.trials.judge`).
        kinematic_seats: Target -> whether the kinematic judge set its seat on the same
            attempts (judge ``both``; None otherwise).
    """

    task: int
    env_index: int
    method: str
    velocity: float
    R: float
    completion_rate: float
    seats_set: int
    time_s: float | None
    nav_distance_m: float | None
    arm_time_s: float | None
    sides: dict[str, str]
    order: list[str]
    F: float | None
    C: float | None
    U: float | None
    unload_fea: dict[str, float | None]
    side_feasibility: dict[str, dict[str, float | None]]
    side_distance_m: dict[str, dict[str, float | None]]
    far_sides: int
    seats: dict[str, bool]
    reasons: dict[str, str]
    replans: int
    attempts: list[list]
    planning_s: float
    gt_goal_fea: float | None = None
    gt_side_fea: float | None = None
    judge: str = "kinematic"
    kinematic_seats: dict[str, bool] | None = None

    def to_json(self) -> dict[str, Any]:
        """A JSON object (strict: no NaN or infinity)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunRecord:
        """Inverse of :meth:`to_json`.

        Raises:
            ValueError: missing or unknown keys.
        """
        return _from_json(cls, data)


@dataclass(frozen=True)
class DifficultyRecord:
    """Ground truth of one task: how much area lets the robot unload, and how good Psi is.

    Attributes:
        trials: Monte-Carlo trials per label cell.
        area_m2: Total area (m^2) of cells from which at least one trial succeeded, summed
            over the task's targets (smaller = harder).
        target_area_m2: Target -> that area.
        side_area_m2: Target -> side -> that area.
        gt_fea: Target -> side -> ground-truth Fea^t (exact Eq. 4 expectation under Smp).
        fcn_fea: Target -> side -> the FCN's Fea^t (empty without an FCN).
        goal_quality: Target -> side -> expected ground-truth success of one goal chosen by
            each rule (``fcn_smp_gt``, ``close_uniform_gt``, ``close_free_uniform_gt``,
            ``fcn_selector_gt``: per selector name), and ``any_feasible``,
            ``fcn_infeasible_mass``.
    """

    trials: int
    area_m2: float
    target_area_m2: dict[str, float]
    side_area_m2: dict[str, dict[str, float]]
    gt_fea: dict[str, dict[str, float]]
    fcn_fea: dict[str, dict[str, float]] = field(default_factory=dict)
    goal_quality: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DifficultyRecord:
        return _from_json(cls, data)


def _from_json(cls, data: dict[str, Any]):
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__}: expected an object, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    required = {f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
    unknown, missing = sorted(set(data) - names), sorted(required - set(data))
    if unknown or missing:
        raise ValueError(f"{cls.__name__}: unknown keys {unknown}, missing keys {missing}")
    return cls(**data)
