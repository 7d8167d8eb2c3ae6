"""Whole-table tasks: ``n`` place settings at distinct seats, up to the table's 16.

The studies' tasks (:mod:`~grop_drake.evaluation.tasks`) hold three targets at least
``targets.min_separation`` apart; a whole table cannot keep that (across the 0.9 m table two
place settings sit ~0.3 m apart). A *table task* takes the first ``n`` seats of one
``sample_targets(scenario, env, slots, seed)`` draw (the ``seats`` placement: one target per
seat slot, the slots in a seeded random order), sorted by x and named ``t1..tn``; so the
targets of ``n`` are the first ``n`` of the same draw for every ``n`` (the scale study's
tasks are nested).

Seeds (a namespace of their own, disjoint from the studies' and the training data's):
environment ``make_environment(scenario, seed_of(TABLE_ENV_TAG, seed, k))`` and targets
``seed_of(TABLE_TARGET_TAG, seed, k)`` for task ``k``; the planning seed is
``seed_of(PLAN_TAG, TABLE_ENV_TAG, seed, k)`` and the execution seed
``seed_of(EXEC_TAG, TABLE_ENV_TAG, seed, k)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grop_drake.evaluation.tasks import EXEC_TAG, PLAN_TAG, TaskError, seed_of
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment, make_environment, sample_targets

__all__ = ["TABLE_ENV_TAG", "TABLE_TARGET_TAG", "TableTask", "make_table_task", "table_targets"]

TABLE_ENV_TAG = 0x7AB1E5E7
TABLE_TARGET_TAG = 0x7AB1E7A6


def table_targets(scenario: Scenario, env: Environment, n: int,
                  seed: int) -> dict[str, np.ndarray]:
    """``n`` place settings at distinct seats (the first ``n`` of one seeded draw), by x.

    Raises:
        TaskError: ``n`` is not in 1..(the table's seat count along its long sides).
    """
    if not scenario.targets.placement == "seats":
        raise TaskError("table tasks need targets.placement = seats")
    # More than the table has: every long-side seat, in the draw's seeded random order.
    every_seat = sample_targets(scenario, env, 10_000, seed)
    if not 1 <= int(n) <= len(every_seat):
        raise TaskError(f"a table task has 1..{len(every_seat)} place settings, got {n}")
    pts = every_seat[: int(n)]
    pts = sorted(np.round(pts, 6), key=lambda p: float(p[0]))
    return {f"t{i + 1}": np.asarray(p, dtype=float) for i, p in enumerate(pts)}


@dataclass(frozen=True)
class TableTask:
    """One whole-table task (plain data).

    Attributes:
        index: Task index ``k``.
        environment: The environment.
        targets: Name -> [x, y, z].
        plan_seed: The planners' seed (the same for every method).
        exec_seed: The execution seed (the same for every method).
    """

    index: int
    environment: Environment
    targets: dict
    plan_seed: int
    exec_seed: int


def make_table_task(scenario: Scenario, n: int, seed: int, k: int) -> TableTask:
    """Task ``k`` of root seed ``seed`` with ``n`` place settings (see the module docstring)."""
    env = make_environment(scenario, seed_of(TABLE_ENV_TAG, seed, k))
    targets = table_targets(scenario, env, n, seed_of(TABLE_TARGET_TAG, seed, k))
    return TableTask(k, env, targets, seed_of(PLAN_TAG, TABLE_ENV_TAG, seed, k),
                     seed_of(EXEC_TAG, TABLE_ENV_TAG, seed, k))
