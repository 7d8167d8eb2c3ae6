"""Closed-loop GROP: re-capture, re-plan the remaining objects after every unload attempt.

The paper's GROP plans once and executes p* open loop: a failed unload leaves its seat empty.
:class:`ClosedLoopGrop` wraps any :class:`~grop_drake.planning.grop.Grop` planner in a
sense-plan-act loop:

1. Round 0 plans the whole task from the robot's start (exactly the open-loop plan when the
   round-0 seed is the open-loop planner's seed) and executes its loads and its *first* unload.
2. After every unload attempt, success or failure, the state is updated -- placed objects are
   at their targets, the others still in the robot's hand (or on the loading table, with a
   limited capacity) -- the top-down images are re-captured and the *remaining* objects are
   re-planned from the robot's actual pose (its noisy landing): a new
   :class:`~grop_drake.task_planning.planner.TaskDescription` with ``robot_start="start"``
   bound to that pose, ``object_locations`` from the state and goals only for the objects
   still to place. Again only the first unload of the new p* is executed.
3. A failed object stays in the hand and keeps its goal: it may be retried ``max_retries``
   times (default once), on either side, with a freshly sampled goal; after that its goal is
   dropped (the seat stays empty and the object stays in the hand).
4. Obstacle changes: ``changes[a]`` (after the ``a``-th unload attempt, 0-based) replaces the
   true world *and* the evaluator (whose renderer sees the changed scene), so the images are
   re-captured in the new scene and the next plans use the new heatmaps.

Re-capturing in an unchanged scene renders the same image (the renderer is deterministic and
the images show obstacles only, like the dataset's), so the evaluator's per-target heatmap
cache is reused there; a change of scene comes with a new evaluator. Round ``r > 0`` plans
with seed ``SeedSequence((REPLAN_TAG, seed, r))`` so that a retried side gets a new goal
sample. Execution mirrors :func:`~grop_drake.planning.execution.execute_plan` (same landing
and failure rules); the ``i``-th executed action pair (loads included, over all rounds) is
seeded ``(exec_seed, i)``, so up to the first failure the landing noise is the open-loop
run's.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FeasibilityEvaluator
from grop_drake.planning.execution import (
    ExecutedAction,
    ExecutionResult,
    execute_load,
    execute_unload,
)
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.plans import GropResult
from grop_drake.task_planning import IN_HAND, Load, TaskDescription, TaskPlanner
from grop_drake.trials.judge import KINEMATIC, Judge
from grop_drake.trials.trial import TrialWorld

__all__ = ["REPLAN_TAG", "ClosedLoopGrop", "ClosedLoopResult", "ReplanRound"]

REPLAN_TAG = 0x2E91A



@dataclass(frozen=True, eq=False)
class ReplanRound:
    """One sense-plan-act round.

    Attributes:
        index: Round number (0 = the initial plan).
        seed: The planner seed of this round.
        result: The planning result (p* and its alternatives).
        executed: The pairs executed in this round (loads, then one unload attempt).
        start: The robot pose the round planned from.
    """

    index: int
    seed: int
    result: GropResult
    executed: tuple[ExecutedAction, ...]
    start: np.ndarray


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """The outcome of a closed-loop run.

    Attributes:
        method: Reported name.
        rounds: Every round, in order.
        actions: Every executed pair, in order (loads and all unload attempts).
        targets: The task's targets with a goal object.
        velocity: Base speed for the execution time (m/s).
    """

    method: str
    rounds: tuple[ReplanRound, ...]
    actions: tuple[ExecutedAction, ...]
    targets: tuple[str, ...]
    velocity: float

    @property
    def unload_attempts(self) -> tuple[ExecutedAction, ...]:
        return tuple(a for a in self.actions if a.is_unload)

    @property
    def seats(self) -> dict[str, bool]:
        """Target -> whether some attempt set its seat."""
        out = {t: False for t in self.targets}
        for a in self.unload_attempts:
            out[a.target_name] = out.get(a.target_name, False) or bool(a.success)
        return out

    @property
    def completion_rate(self) -> float:
        """Fraction of the targets whose seat is set (retries do not count twice)."""
        seats = self.seats
        return sum(seats.values()) / len(seats) if seats else 1.0

    @property
    def nav_distance(self) -> float:
        return float(sum(a.nav_distance for a in self.actions))

    @property
    def arm_time(self) -> float:
        return float(sum(a.arm_duration for a in self.actions))

    @property
    def total_time(self) -> float:
        """Driven distance / velocity + arm time over every executed pair (s)."""
        return self.nav_distance / self.velocity + self.arm_time

    def execution(self) -> ExecutionResult:
        """The executed pairs as an :class:`ExecutionResult` (for figures and replays; its
        ``completion_rate`` counts attempts, use :attr:`completion_rate` instead)."""
        return ExecutionResult(self.method, self.actions, self.velocity)

    def __repr__(self) -> str:
        done = sum(self.seats.values())
        return (f"ClosedLoopResult({self.method}: {done}/{len(self.targets)} seats, "
                f"{len(self.rounds)} rounds, {len(self.unload_attempts)} attempts, "
                f"{self.nav_distance:.1f} m, {self.total_time:.1f} s)")


class ClosedLoopGrop:
    """GROP in a sense-plan-act loop (see the module docstring).

    Args:
        config: The planner configuration of every round.
        cost_model: Cst.
        seed: Round 0's planner seed (use the open-loop planner's seed to share its p*).
        task_planner: Plnr^t shared by the rounds (and with other methods of the task).
        max_retries: Extra attempts per failed object.
        name: Reported method name.
    """

    def __init__(self, config: PlannerConfig, cost_model: CostModel, seed: int, *,
                 task_planner: TaskPlanner | None = None, max_retries: int = 1,
                 name: str = "grop_replan"):
        if int(max_retries) < 0:
            raise ValueError(f"max_retries must be >= 0, got {max_retries}")
        self.config = config
        self.cost_model = cost_model
        self.task_planner = task_planner
        self.seed = int(seed)
        self.max_retries = int(max_retries)
        self.name = name

    def __repr__(self) -> str:
        return f"ClosedLoopGrop({self.name}, seed={self.seed}, max_retries={self.max_retries})"

    def planner(self, seed: int, evaluator: FeasibilityEvaluator) -> Grop:
        """The planner of one round (a subclass may wrap it, e.g. to perturb a round)."""
        return Grop(evaluator, self.cost_model, self.config, seed, task_planner=self.task_planner)

    def round_seed(self, index: int) -> int:
        """The planner seed of round ``index``."""
        if index == 0:
            return self.seed
        return int(np.random.SeedSequence((REPLAN_TAG, self.seed, int(index)))
                   .generate_state(1)[0])

    def run(self, world: TrialWorld, evaluator: FeasibilityEvaluator, task: TaskDescription,
            targets: Mapping[str, np.ndarray], exec_seed: int, *,
            x_init: np.ndarray | None = None, velocity: float | None = None,
            record_paths: bool = False,
            changes: Mapping[int, tuple[TrialWorld, FeasibilityEvaluator]] | None = None,
            judge: Judge = KINEMATIC) -> ClosedLoopResult:
        """Plans and executes ``task`` in closed loop.

        Args:
            world: The true world (its navigator and trial machinery).
            evaluator: Psi in the current scene.
            task: The task (objects on the loading table, goals = targets).
            targets: Target name -> world position.
            exec_seed: Execution seed; the i-th executed pair is seeded ``(exec_seed, i)``.
            x_init: Robot start pose (default ``world.start``).
            velocity: Base speed for the execution time (default: the scenario's).
            record_paths: Record driven base paths (figures, replays).
            changes: Attempt index -> (new world, new evaluator) after that attempt.
            judge: Who decides each unload (default the kinematic model).

        Returns:
            The :class:`ClosedLoopResult`.
        """
        changes = dict(changes or {})
        velocity = float(velocity if velocity is not None
                         else world.scenario.navigation.velocity)
        pose = np.array(world.start if x_init is None else world.occupancy.check_pose(x_init),
                        dtype=float)
        goals = {o: g for o, g in task.goals.items() if g != IN_HAND}
        in_hand = {o for o, p in task.object_locations.items() if p == IN_HAND}
        placed: dict[str, str] = {o: p for o, p in task.object_locations.items()
                                  if p not in (IN_HAND,) and p in task.targets}
        failures: dict[str, int] = {}
        dropped: set[str] = set()
        actions: list[ExecutedAction] = []
        rounds: list[ReplanRound] = []
        max_rounds = len(task.objects) * (self.max_retries + 1) + 1
        for index in range(max_rounds):
            pending = {o: g for o, g in goals.items()
                       if o not in dropped and placed.get(o) != g}
            if not pending:
                break
            if index == 0:
                description = task
            else:
                locations = {o: IN_HAND for o in in_hand}
                locations.update({o: t for o, t in placed.items()})
                for o, p in task.object_locations.items():
                    if o not in locations and o not in in_hand and p not in (IN_HAND,):
                        locations[o] = p
                description = TaskDescription(
                    objects=task.objects, goals=pending, targets=task.targets,
                    sides=task.sides, loading_sides=task.loading_sides,
                    object_locations=locations, robot_start="start", capacity=task.capacity,
                    forbidden=task.forbidden)
            seed = self.round_seed(index)
            geometry = LocationGeometry(world, targets, x_init=pose)
            result = self.planner(seed, evaluator).plan(description, geometry)
            start_pose = pose.copy()
            if not result.is_feasible:  # no goal reachable for some pending object: stop
                rounds.append(ReplanRound(index, seed, result, (), start_pose))
                break
            executed: list[ExecutedAction] = []
            attempted = False
            for ps in result.best_plan.pairs:
                i = len(actions)
                if isinstance(ps.pair.manipulate, Load):
                    action, pose = execute_load(world, ps, pose, i, record_paths)
                    in_hand.add(ps.pair.manipulate.obj)
                else:
                    action, pose = execute_unload(world, ps, pose, (int(exec_seed), i), i,
                                                  record_paths, judge)
                    attempted = True
                    obj = ps.pair.manipulate.obj
                    if action.success:
                        placed[obj] = ps.pair.manipulate.target
                        in_hand.discard(obj)
                    else:
                        failures[obj] = failures.get(obj, 0) + 1
                        if failures[obj] > self.max_retries:
                            dropped.add(obj)
                actions.append(action)
                executed.append(action)
                if attempted:
                    break
            rounds.append(ReplanRound(index, seed, result, tuple(executed), start_pose))
            if not attempted:
                break
            # Every round makes exactly one attempt, so round ``index`` is attempt ``index``.
            if index in changes:
                world, evaluator = changes[index]
        return ClosedLoopResult(self.name, tuple(rounds), tuple(actions),
                                tuple(sorted(set(goals.values()))), velocity)
