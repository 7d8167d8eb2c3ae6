"""The standoff goal rule (issue 20): geometry, nudging, ends, and its registry method."""

import math

import numpy as np
import pytest

from grop_drake.evaluation.methods import get_method
from grop_drake.planning.config import PlannerConfig, StandoffGoals
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import UniformEvaluator
from grop_drake.planning.goals.standoff import edge_candidates, standoff_goal
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import Location, TaskDescription
from grop_drake.trials.trial import TrialWorld, facing_heading, run_trial
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import ChairPose, Environment
from grop_drake.world.tables import table_geometry

# The default table: centre (0, 0), 4.8 m x 0.9 m. "mid" is an own-side interior place
# setting on the south side, "end" one 0.2 m from the -x end.
TARGETS = {"mid": [0.3, -0.15], "end": [-2.2, -0.15]}


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


def _geometry(scenario, chairs=()):
    table = table_geometry(scenario)
    world = TrialWorld(scenario, Environment(seed=0, chairs=tuple(chairs), table=table))
    return LocationGeometry(world, TARGETS)


@pytest.fixture(scope="module")
def empty(scenario):
    return _geometry(scenario)


def test_straight_in_front_of_the_target_at_the_standoff(empty):
    table = empty.table
    for standoff in (0.3, 0.4):
        rule = StandoffGoals(standoff=standoff, ends=False)
        goal = standoff_goal(empty, Location.near("mid", "south"), rule)
        assert goal[0] == pytest.approx(0.3)
        assert goal[1] == pytest.approx(table.center[1] - table.half[1] - standoff)
        assert goal[2] == pytest.approx(facing_heading(goal[:2], empty.targets["mid"]))
        # The far side: the north edge, the same distance clear of it.
        far = standoff_goal(empty, Location.near("mid", "north"), rule)
        assert far[1] == pytest.approx(table.center[1] + table.half[1] + standoff)


def test_the_nearest_edge_includes_the_table_ends(empty):
    table = empty.table
    rule = StandoffGoals(standoff=0.4)
    goal = standoff_goal(empty, Location.near("end", "south"), rule)
    # 0.2 m from the end: the end is nearer than the long edge (0.45 - 0.15 = 0.3 m).
    assert goal[0] == pytest.approx(table.center[0] - table.half[0] - 0.4)
    assert goal[1] == pytest.approx(-0.15)
    no_ends = standoff_goal(empty, Location.near("end", "south"),
                            StandoffGoals(standoff=0.4, ends=False))
    assert no_ends[1] == pytest.approx(table.center[1] - table.half[1] - 0.4)
    # On the far side the end pose stays in that side's half (north: y >= the split).
    north = standoff_goal(empty, Location.near("end", "north"), rule)
    assert north[0] == pytest.approx(table.center[0] - table.half[0] - 0.4)
    assert north[1] >= table.center[1]
    edges = edge_candidates(empty, empty.targets["end"], "south", rule)
    d = [np.linalg.norm(p - empty.targets["end"][:2]) for p, _ in edges]
    assert d == sorted(d) and len(edges) == 3


def test_nudged_along_the_edge_to_a_free_pose(scenario, empty):
    # A chair right where the standoff pose would be.
    chair = ChairPose(0.3, -0.45 - 0.35, math.pi / 2)
    blocked = _geometry(scenario, [chair])
    rule = StandoffGoals(standoff=0.41, nudge_step=0.05, max_nudge=1.0, ends=False)
    plain = standoff_goal(empty, Location.near("mid", "south"), rule)
    goal = standoff_goal(blocked, Location.near("mid", "south"), rule)
    assert not blocked.pose_free(plain)
    assert blocked.pose_free(goal)
    shift = goal[0] - 0.3
    assert goal[1] == pytest.approx(plain[1])
    assert abs(shift) > 0.1
    assert shift / 0.05 == pytest.approx(round(shift / 0.05), abs=1e-9)  # whole steps
    # A coarser step lands elsewhere (the step is wired).
    coarse = standoff_goal(blocked, Location.near("mid", "south"),
                           StandoffGoals(standoff=0.41, nudge_step=0.3, max_nudge=1.0,
                                         ends=False))
    assert abs(coarse[0] - 0.3) == pytest.approx(0.3) or abs(coarse[0] - 0.3) == \
        pytest.approx(0.6)
    # No nudge allowed: the region's free cell nearest the target (never a blocked pose).
    fallback = standoff_goal(blocked, Location.near("mid", "south"),
                             StandoffGoals(standoff=0.41, max_nudge=0.0, ends=False))
    region = blocked.region(Location.near("mid", "south"))
    assert any(np.allclose(fallback, p) for p in region.poses)


def test_the_goal_succeeds_where_the_rule_says(empty):
    goal = standoff_goal(empty, Location.near("mid", "south"), StandoffGoals())
    wins = [run_trial(empty.world, empty.targets["mid"], goal, (1, k)).success
            for k in range(10)]
    assert np.mean(wins) >= 0.8
    # Too far from the edge the arm cannot reach: the rule's reach bound finds no pose on
    # the edge and falls back to a region cell.
    far = standoff_goal(empty, Location.near("mid", "south"), StandoffGoals(standoff=1.2,
                                                                            ends=False))
    assert far[1] > -0.45 - 1.2


def test_validation():
    with pytest.raises(ValueError, match="standoff"):
        StandoffGoals(standoff=0.0)
    with pytest.raises(ValueError, match="nudge_step"):
        StandoffGoals(nudge_step=-1.0)
    with pytest.raises(ValueError, match="max_nudge"):
        StandoffGoals(max_nudge=math.nan)
    config = PlannerConfig(goals=StandoffGoals(standoff=0.3))
    assert config.to_json()["goals"] == {"standoff": {"standoff": 0.3, "nudge_step": 0.1,
                                                      "max_nudge": 0.6, "ends": True}}


def test_petlon_standoff_plans_with_the_rule(scenario, empty):
    method = get_method("petlon_standoff")
    assert method.no_learning and not method.baseline
    psi = UniformEvaluator(0.5, empty.image_geometry)
    planner = Grop(psi, CostModel.from_scenario(scenario), method.planner, 0)
    result = planner.plan(TaskDescription.for_targets(tuple(TARGETS)), empty)
    for (name, side), goal in result.side_goals.items():
        expected = standoff_goal(empty, Location.near(name, side), method.planner.goals)
        np.testing.assert_array_equal(goal, expected)
        # Fea^t of a single goal is Psi's value there.
        assert result.side_feasibility[(name, side)] == pytest.approx(0.5)
    best = result.best_plan
    assert min(s.C for s in result.ranked) == best.C  # PETLON's rule: least cost
