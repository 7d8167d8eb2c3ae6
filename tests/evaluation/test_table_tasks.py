"""Whole-table tasks: distinct seats, nested in n, seeded, bounded by the table."""

import numpy as np
import pytest

from grop_drake.evaluation.table_tasks import make_table_task, table_targets
from grop_drake.evaluation.tasks import TaskError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


def test_targets_are_distinct_seats_nested_in_n(scenario):
    env = make_environment(scenario, 2)
    full = table_targets(scenario, env, 16, 9)
    assert list(full) == [f"t{i}" for i in range(1, 17)]
    xs = [p[0] for p in full.values()]
    assert xs == sorted(xs)
    # 16 seats: 8 slots per long side, each used once (both sides of the table).
    south = sorted(p[0] for p in full.values() if p[1] < env.table.center[1])
    north = sorted(p[0] for p in full.values() if p[1] > env.table.center[1])
    assert len(south) == len(north) == 8 and np.all(np.diff(south) > 0.3)
    five = table_targets(scenario, env, 5, 9)
    assert {tuple(p) for p in five.values()} <= {tuple(p) for p in full.values()}
    other = table_targets(scenario, env, 5, 10)
    assert {tuple(p) for p in other.values()} != {tuple(p) for p in five.values()}
    with pytest.raises(TaskError, match="1..16"):
        table_targets(scenario, env, 17, 9)


def test_table_task_seeds(scenario):
    a, b = make_table_task(scenario, 4, 0, 0), make_table_task(scenario, 4, 0, 1)
    again = make_table_task(scenario, 4, 0, 0)
    assert a.environment.seed == again.environment.seed != b.environment.seed
    assert a.plan_seed != b.plan_seed and a.exec_seed != a.plan_seed
    assert all(np.array_equal(a.targets[k], again.targets[k]) for k in a.targets)
