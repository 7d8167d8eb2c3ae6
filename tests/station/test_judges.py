"""The judge switch: the same attempt decided by the kinematic model and by physics."""

import numpy as np
import pytest

from grop_drake.evaluation.records import RunRecord
from grop_drake.evaluation.stats import judge_agreement, summarize
from grop_drake.feasibility.image_geometry import LabelGrid
from grop_drake.planning.execution import execute_unload
from grop_drake.planning.plans import PairScore
from grop_drake.station import PhysicsJudge, make_judge
from grop_drake.task_planning import ActionPair, Location, Navigate, Unload
from grop_drake.trials import KINEMATIC, FailureReason, TrialWorld, compute_heatmap
from grop_drake.trials.judge import JUDGE_NAMES
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment

# An attempt the kinematic model passes and physics fails: the base, landed close to the
# table, touches it (found by a search over near-table starts; the full mode agrees).
ENV_SEED = 100
TARGET = np.array([-1.548272260091693, 0.1029770908305151, 0.75])
START = np.array([-1.4237, 0.8408, -1.6071])
GOAL = np.array([-1.512, 0.8395, -1.62])
SEED = (0, 1, 2, 2)


@pytest.fixture(scope="module")
def world():
    s = LoadScenario()
    return TrialWorld(s, make_environment(s, ENV_SEED))


def test_judges_by_name():
    assert make_judge("kinematic") is KINEMATIC
    assert make_judge("physics") == PhysicsJudge("physics")
    assert make_judge("both").reports_kinematic and not make_judge("physics").reports_kinematic
    assert {make_judge(n).name for n in JUDGE_NAMES} == set(JUDGE_NAMES)
    with pytest.raises(ValueError, match="judge: expected one of kinematic, physics, both"):
        make_judge("simulated")
    with pytest.raises(ValueError, match="mode"):
        PhysicsJudge("physics", mode="fast")
    assert PhysicsJudge().manifest() == {"judge": "physics", "physics_mode": "unload_only"}


def test_physics_decides_where_the_kinematic_model_is_blind(world):
    kinematic = KINEMATIC.trial(world, TARGET, GOAL, SEED, start=START)
    assert kinematic.success and kinematic.kinematic_success is None
    both = make_judge("both").trial(world, TARGET, GOAL, SEED, start=START)
    assert not both.success and both.reason == FailureReason.ROBOT_CONTACT
    assert both.kinematic_success is True and both.placed is None
    # The same attempt: the same landing draw and drive.
    np.testing.assert_array_equal(both.landed, kinematic.landed)
    assert both.nav_distance == kinematic.nav_distance
    physics = make_judge("physics").trial(world, TARGET, GOAL, SEED, start=START)
    assert not physics.success and physics.kinematic_success is None


def test_physics_memo_reuses_an_identical_attempt(world):
    judge = make_judge("both")
    pw = judge.physics_world(world)
    assert judge.physics_world(world) is pw  # one station per world
    first = judge.trial(world, TARGET, GOAL, SEED, start=START, memo=True)
    size = len(pw.memo)
    again = judge.trial(world, TARGET, GOAL, SEED, start=START, memo=True)
    assert len(pw.memo) == size and again.success == first.success
    assert again.reason == first.reason


def test_heatmap_cells_are_decided_by_the_judge(world):
    grid_world = world
    grid = LabelGrid(2, 4, 0.25, 0.125)
    kin = compute_heatmap(grid_world, TARGET, grid, 1, (7,))
    both = compute_heatmap(grid_world, TARGET, grid, 1, (7,), judge=make_judge("both"))
    assert kin.trial_kinematic is None
    np.testing.assert_array_equal(both.trial_kinematic, kin.trial_success)
    # The fast physics mode never simulates a kinematic failure: physics <= kinematic.
    assert not np.any(both.trial_success & ~kin.trial_success)
    np.testing.assert_array_equal(both.trial_landed, kin.trial_landed)


def _record(seats, kinematic):
    return RunRecord(task=0, env_index=0, method="grop", velocity=0.5, R=1.0,
                     completion_rate=sum(seats.values()) / len(seats),
                     seats_set=sum(seats.values()), time_s=1.0, nav_distance_m=1.0,
                     arm_time_s=1.0, sides={}, order=[], F=None, C=None, U=None, unload_fea={},
                     side_feasibility={}, side_distance_m={}, far_sides=0, seats=seats,
                     reasons={}, replans=1, attempts=[], planning_s=0.0, judge="both",
                     kinematic_seats=kinematic)


def test_agreement_of_the_judges_on_the_same_attempts():
    a = _record({"t1": True, "t2": False}, {"t1": True, "t2": True})
    b = _record({"t1": False, "t2": False}, {"t1": False, "t2": False})
    out = summarize([a, b])
    assert out["completion_rate"] == 0.25
    assert out["kinematic_completion_rate"] == 0.5
    assert out["judge_agreement"] == 0.75
    # A kinematic run has no second verdict: no agreement figures.
    assert judge_agreement([_record({"t1": True}, None)]) == {}
    assert "judge_agreement" not in summarize([a, _record({"t1": True}, None)])


def test_plan_execution_is_decided_by_the_judge(world):
    """``execute_unload`` / ``execute_plan`` hand every unload to the judge they are given."""
    near = Location.near("t1", "north")
    ps = PairScore(ActionPair(Navigate(Location("start"), near), Unload("o1", near, "t1")),
                   0.9, GOAL, 1.0, 1.0, target=TARGET)
    kin, _ = execute_unload(world, ps, START, SEED, 0, False)
    assert kin.success and kin.reason == "ok" and kin.kinematic_success is None
    phys, pose = execute_unload(world, ps, START, SEED, 0, False, make_judge("both"))
    assert not phys.success and phys.reason == "robot_contact"
    assert phys.kinematic_success is True
    np.testing.assert_array_equal(pose, kin.end_pose)  # the same landing either way
