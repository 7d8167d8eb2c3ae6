"""Evaluation tasks and their seeds.

A *task* (:class:`TaskSpec`) is one evaluation environment (a chair layout), three unloading
targets on the banquet table and the robot at the loading table holding nothing, with the
three objects on the loading table (``grop_drake.demo`` is the single-task model of this).

Seeds (all from the root seed and indices; a method never changes another method's numbers):

* evaluation environment ``e``: ``make_environment(scenario, eval_environment_seed(seed, e))``,
  a SeedSequence over ``(EVAL_ENV_TAG, seed, e)``. The dataset collector
  (:mod:`grop_drake.dataset.collect`) derives its environments from ``(0xE7A1, seed, e)``;
  the different leading tag makes the two streams disjoint namespaces, and
  :func:`grop_drake.evaluation.disjoint.check_eval_train_disjoint` verifies it against the
  checkpoint's training data;
* task ``k`` of a study: environment ``k mod num_envs``; targets from
  ``sample_targets(scenario, env, 16, seed')`` with ``seed'`` over ``(EVAL_TARGET_TAG, study,
  seed, k, attempt)`` (the first three that are >= ``scenario.targets.min_separation`` apart,
  sorted by x, named t1..t3);
* planning seed of task ``k``: over ``(PLAN_TAG, study, seed, k)``, the same for every method;
* execution seed of task ``k``: over ``(EXEC_TAG, study, seed, k)``, the same for every
  method, so the i-th action pair of every method's plan sees the same landing noise
  (``execute_plan`` seeds pair ``i`` with ``(exec_seed, i)``): comparisons are paired;
* ground-truth trials: ``(DIFFICULTY_TAG, study, seed, k, j, r, c, trial)`` for target ``j``,
  disjoint from both the training labels and the execution noise.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from grop_drake.errors import UserError
from grop_drake.world.scenario import Scenario
from grop_drake.world.scene import Environment, make_environment, sample_targets

__all__ = ["DIFFICULTY_TAG", "EVAL_ENV_TAG", "EVAL_TARGET_TAG", "EXEC_TAG", "MIN_ROOT_SEED",
           "PLAN_TAG",
           "TaskError", "TaskSpec", "eval_environment_seed", "make_tasks", "seed_of",
           "study_tag"]

# Domain tags of the evaluation seed streams (collect.py uses 0xE7A1 / 0x7A26 for training).
EVAL_ENV_TAG = 0xE7A1E7A1
EVAL_TARGET_TAG = 0x7A26E7A1
PLAN_TAG = 0x9A11
EXEC_TAG = 0xE8EC
DIFFICULTY_TAG = 0xD1FF
#: Root seeds of the world calibration (and the selector probe on its tasks) start here; the
#: studies use smaller ones. Defined here with the other seed namespaces so that the CLIs can
#: check ``--seed`` without importing the calibration (which loads Drake and torch).
MIN_ROOT_SEED = 7000
#: Targets per task (the paper's three objects).
TARGETS_PER_TASK = 3


class TaskError(UserError, ValueError):
    """Tasks that cannot be made (e.g. targets that cannot be separated on the table)."""


def seed_of(*words: int) -> int:
    """One 32-bit seed from a SeedSequence over ``words``."""
    return int(np.random.SeedSequence([int(w) for w in words]).generate_state(1)[0])


def study_tag(study: str) -> int:
    """The integer tag of a study name (part of every task seed of that study)."""
    return zlib.crc32(study.encode())


def eval_environment_seed(seed: int, env_index: int) -> int:
    """The ``make_environment`` seed of evaluation environment ``env_index``."""
    return seed_of(EVAL_ENV_TAG, seed, env_index)


@dataclass(frozen=True)
class TaskSpec:
    """One evaluation task, as plain data (crosses process boundaries).

    Attributes:
        index: Task index ``k`` within its study.
        env_index: Evaluation environment index.
        environment_json: ``environment.to_json()``.
        targets: Three [x, y, z] targets, sorted by x (named t1, t2, t3).
        seed_key: ``(study tag, seed, k)``; every seed of the task derives from it.
    """

    index: int
    env_index: int
    environment_json: str
    targets: tuple[tuple[float, float, float], ...]
    seed_key: tuple[int, int, int]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f"t{i + 1}" for i in range(len(self.targets)))

    @property
    def env_seed(self) -> int:
        return int(json.loads(self.environment_json)["seed"])

    @property
    def plan_seed(self) -> int:
        """The planners' seed (the same for every method)."""
        return seed_of(PLAN_TAG, *self.seed_key)

    @property
    def exec_seed(self) -> int:
        """The execution seed (the same for every method: paired landing noise)."""
        return seed_of(EXEC_TAG, *self.seed_key)

    def target_map(self) -> dict[str, np.ndarray]:
        """Target name -> [x, y, z]."""
        return {n: np.asarray(t, dtype=float) for n, t in zip(self.names, self.targets,
                                                              strict=True)}

    def environment(self) -> Environment:
        """The :class:`~grop_drake.world.scene.Environment`."""
        return Environment.from_dict(json.loads(self.environment_json))


def _task_targets(scenario: Scenario, environment: Environment, seed_key: tuple[int, ...],
                  count: int = TARGETS_PER_TASK) -> np.ndarray:
    separation = scenario.targets.min_separation
    for attempt in range(64):
        pool = sample_targets(scenario, environment, 16,
                              seed_of(EVAL_TARGET_TAG, *seed_key, attempt))
        chosen: list[np.ndarray] = []
        for p in pool:
            if all(np.linalg.norm(p[:2] - q[:2]) >= separation for q in chosen):
                chosen.append(p)
            if len(chosen) == count:
                out = np.array(sorted(chosen, key=lambda q: float(q[0])))
                return np.round(out, 6)
    raise TaskError(f"cannot place {count} targets {separation} m apart on the table")


def make_tasks(scenario: Scenario, num_tasks: int, num_envs: int, seed: int, study: str,
               env_indices: Sequence[int] | None = None,
               env_seed: Callable[[int, int], int] = eval_environment_seed) -> list[TaskSpec]:
    """The tasks of a study: task ``k`` lives in environment ``env_indices[k mod n]``.

    Args:
        scenario: The scenario (environment generator and target parameters).
        num_tasks: Number of tasks.
        num_envs: Number of evaluation environments (ignored with ``env_indices``).
        seed: Root seed.
        study: Study name (``fig3``, ``table1``, ...): separates the task streams.
        env_indices: Explicit evaluation environment indices (e.g. ``[0]`` for one env).
        env_seed: ``(seed, env_index) -> make_environment seed``: the environments' seed
            namespace (default the evaluation's, :func:`eval_environment_seed`; the world
            calibration has its own,
            :func:`~grop_drake.studies.calibration.candidates.calibration_environment_seed`).

    Returns:
        The tasks, in index order.
    """
    if num_tasks < 1 or num_envs < 1:
        raise TaskError(f"num_tasks and num_envs must be >= 1, got {num_tasks}, {num_envs}")
    envs = list(range(num_envs)) if env_indices is None else [int(e) for e in env_indices]
    cache: dict[int, tuple[Environment, str]] = {}
    tasks = []
    tag = study_tag(study)
    for k in range(num_tasks):
        e = envs[k % len(envs)]
        if e not in cache:
            env = make_environment(scenario, int(env_seed(int(seed), e)))
            cache[e] = (env, env.to_json())
        env, env_json = cache[e]
        key = (tag, int(seed), k)
        targets = _task_targets(scenario, env, key)
        tasks.append(TaskSpec(k, e, env_json, tuple(tuple(map(float, t)) for t in targets),
                              key))
    return tasks
