"""CollisionQueries (grop_drake.manipulation.collision): SceneGraph's HasCollisions answers the
configuration and edge checks exactly as the SceneGraphCollisionChecker does, and the
verification refuses the fast path wherever the two could mean different things."""

import numpy as np
import pytest

from grop_drake.manipulation.collision import CollisionQueries
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.planning_model import MakeCollisionChecker, MakePlanningDiagram
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment


@pytest.fixture(scope="module")
def world():
    """A calibrated-world environment with chairs (the fast path is what trials use)."""
    scenario = LoadScenario()
    environment = make_environment(scenario, 3)
    assert len(environment.chairs) >= 3
    return TrialWorld(scenario, environment)


def _configurations(world, n, seed, arm_sigma):
    """Robot configurations around the table: bases beside it, arms around the carry pose
    (a mix of free ones and ones that hit the table, chairs or the robot itself)."""
    rng = np.random.default_rng(seed)
    table = world.environment.table
    out = []
    for _ in range(n):
        side = rng.choice([-1.0, 1.0])
        base = np.array([table.center[0] + rng.uniform(-1.5, 1.5),
                         table.center[1] + side * (table.size[1] / 2 + rng.uniform(0.35, 0.8)),
                         -side * np.pi / 2 + rng.normal(0.0, 0.3)])
        out.append(world.q_full(base, Q_CARRY + rng.normal(0.0, arm_sigma, 6)))
    return out


def test_trials_use_the_fast_path(world):
    assert world.collision.fast
    assert world.motion.collision is world.collision
    assert "HasCollisions" in repr(world.collision)


def test_configurations_agree_with_the_checker(world):
    qs = _configurations(world, 600, 0, 0.5)
    checker = [bool(world.checker.CheckConfigCollisionFree(q)) for q in qs]
    fast = [world.collision.config_free(q) for q in qs]
    assert fast == checker
    # Both answers occur often enough for the agreement to mean something.
    assert 60 <= sum(checker) <= 540


def test_edges_agree_with_the_checker(world):
    starts = [q for q in _configurations(world, 800, 1, 0.15)
              if world.checker.CheckConfigCollisionFree(q)][:120]
    assert len(starts) == 120
    rng = np.random.default_rng(2)
    checker, fast, blocked_between_free_ends = [], [], 0
    for q1 in starts:
        q2 = q1.copy()
        q2[world.arm_indices] += rng.normal(0.0, 0.5, 6)  # the base stays, the arm moves
        free = bool(world.checker.CheckEdgeCollisionFree(q1, q2))
        checker.append(free)
        fast.append(world.collision.edge_free(q1, q2))
        blocked_between_free_ends += not free and world.collision.config_free(q2)
    assert fast == checker
    assert 12 <= sum(checker) <= 108
    # Some edges collide only between two free ends: the samples along them were walked.
    assert blocked_between_free_ends >= 2


def test_reference_mode_delegates_to_the_checker(world):
    reference = CollisionQueries(world.checker, use_scene_graph_query=False)
    assert not reference.fast
    qs = _configurations(world, 50, 3, 0.5)
    assert [reference.config_free(q) for q in qs] == \
        [bool(world.checker.CheckConfigCollisionFree(q)) for q in qs]


def test_non_finite_configurations_are_refused(world):
    q = world.q_full(np.array([0.0, -1.5, 0.0]))
    bad = q.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        world.collision.config_free(bad)
    with pytest.raises(ValueError, match="finite"):
        world.collision.edge_free(bad, q)


def _checker(scenario, environment, **padding):
    model = MakePlanningDiagram(scenario, environment)
    checker = MakeCollisionChecker(model)
    for name, value in padding.items():
        getattr(checker, name)(value)
    return model, checker


def test_padding_means_the_checker_answers(world):
    _, checker = _checker(world.scenario, world.environment,
                          SetPaddingAllRobotEnvironmentPairs=0.02)
    assert not CollisionQueries(checker).fast


def test_a_pair_filtered_only_in_the_checker_means_the_checker_answers(world):
    """The checker ignores a (gripper, table) collision that SceneGraph would still report."""
    model, checker = _checker(world.scenario, world.environment)
    assert CollisionQueries(checker).fast
    plant = model.plant
    gripper = plant.GetBodyIndices(model.robot.gripper)[0]
    table = plant.GetBodyByName("table_link", plant.GetModelInstanceByName("banquet_table"))
    checker.SetCollisionFilteredBetween(plant.get_body(gripper), table, True)
    assert not CollisionQueries(checker).fast
