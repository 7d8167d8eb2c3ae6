"""Physics decides: trials in both modes, and a planned episode in closed loop."""

import numpy as np
import pytest

from grop_drake.station import (
    PARKED,
    MakeExecutionDiagram,
    PhysicsTrialWorld,
    run_physics_trial,
    simulate_episode,
)
from grop_drake.trials.trial import facing_heading
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment, sample_targets


@pytest.fixture(scope="module")
def pw():
    s = LoadScenario()
    return PhysicsTrialWorld(s, make_environment(s, 21000))


def _near_goal(pw, j=0, distance=0.75):
    """Target ``j`` of the environment's sampled place settings, and a goal ``distance`` in
    front of it on its side of the table."""
    target = sample_targets(pw.scenario, pw.environment, 4, 21000)[j]
    side = -1.0 if target[1] < pw.environment.table.center[1] else 1.0
    xy = target[:2] + (0.0, side * distance)
    return target, np.array([xy[0], xy[1], facing_heading(xy, target)])


def test_unload_only_places_what_the_kinematic_model_placed(pw):
    target, goal = _near_goal(pw, 1)
    out = run_physics_trial(pw, target, goal, (5, 0), mode="unload_only")
    assert out.kinematic.success
    assert out.success and out.status == "placed" and out.contacts == ()
    # The same draws: the base stood at the kinematic landing, the object within tolerance.
    np.testing.assert_allclose(out.placement.landed, out.kinematic.landed, atol=1e-6)
    assert out.error <= pw.scenario.manipulation.unload_tolerance
    assert 1.0 < out.sim_time < 10.0


def test_full_mode_drives_observes_and_plans_where_the_base_stopped(pw):
    target, goal = _near_goal(pw, 1)
    out = run_physics_trial(pw, target, goal, (5, 0), mode="full")
    assert out.success
    landed = out.placement.landed
    # The servo stops within millimetres of the noisy landing x'; the unload was planned
    # there, not at the kinematic pose.
    assert 0 < np.linalg.norm(landed[:2] - out.kinematic.landed[:2]) < 0.01
    assert out.sim_time > 5.0  # the drive from the start was simulated


def test_kinematic_failures_are_skipped_only_when_asked(pw):
    target, goal = _near_goal(pw, 1, distance=1.6)  # beyond the arm's reach
    skipped = run_physics_trial(pw, target, goal, (5, 1), mode="unload_only")
    assert not skipped.kinematic.success and skipped.status == "skipped"
    assert not skipped.success and skipped.sim_time == 0.0
    simulated = run_physics_trial(pw, target, goal, (5, 1), mode="unload_only",
                                  skip_kinematic_failures=False)
    assert simulated.status == "not_attempted" and simulated.reason == "unreachable"
    assert simulated.sim_time > 0.0
    with pytest.raises(ValueError, match="mode"):
        run_physics_trial(pw, target, goal, 0, mode="fast")


def test_settle_time_and_tolerance_are_wired():
    s = LoadScenario(scenario_text="{simulation: {settle_time: 1.5}}")
    env = make_environment(s, 21000)
    slow = PhysicsTrialWorld(s, env)
    target, goal = _near_goal(slow, 1)
    base = LoadScenario()
    fast = run_physics_trial(PhysicsTrialWorld(base, env), target, goal, (5, 0))
    assert run_physics_trial(slow, target, goal, (5, 0)).sim_time > fast.sim_time + 1.5


@pytest.mark.slow
def test_a_drive_the_sweep_rejects_touches_the_world_in_full_physics(pw):
    target, goal = _near_goal(pw, 0)
    fast = run_physics_trial(pw, target, goal, (5, 0), mode="unload_only")
    assert fast.kinematic.success and fast.status == "drive_contact"
    full = run_physics_trial(pw, target, goal, (5, 0), mode="full")
    assert not full.success and full.contacts


@pytest.mark.slow
def test_a_planned_episode_loads_picks_from_the_rack_and_places():
    from grop_drake.evaluation.methods import METHODS
    from grop_drake.planning.costs import CostModel
    from grop_drake.planning.grop import Grop
    from grop_drake.planning.locations import LocationGeometry
    from grop_drake.planning.reachability import IrmEvaluator
    from grop_drake.task_planning import TaskDescription

    s = LoadScenario()
    env = make_environment(s, 5)
    table = env.table
    targets = {"t1": np.array([table.center[0] - 0.8, table.center[1] - 0.1, table.top_z]),
               "t2": np.array([table.center[0] + 0.8, table.center[1] + 0.1, table.top_z])}
    ed = MakeExecutionDiagram(s, env, 2)
    geometry = LocationGeometry(ed.executor.world, targets)
    result = Grop(IrmEvaluator(ed.executor.world), CostModel.from_scenario(s),
                  METHODS["grop_irm"].planner, 0).plan(
        TaskDescription.for_targets(tuple(targets)), geometry)
    phases = []
    context = ed.diagram.CreateDefaultContext()
    episode = simulate_episode(ed, result, context=context,
                               on_step=lambda st: phases.append(st.phase))
    assert {"load_drive", "pick_arm", "pick_close", "unload_drive", "unload_arm",
            "released", "done"} <= set(phases)
    assert episode.refused_grasps == ()
    assert len(episode.placements) == 2
    assert all(p.attempted for p in episode.placements)
    assert episode.completion_rate >= 0.5
    # Placed and at rest, an object is parked out of the dynamics (its verdict stands).
    holds = ed.station.active_holds(context)
    assert all(holds[p.object_index] == PARKED for p in episode.placements if p.success)
