"""Table clutter (``scenario.tabletop``, the ``banquet_tabletop`` family): where the generator
puts it, and that the camera, the arm's checks and the environment's JSON all see it."""

import dataclasses
import json

import numpy as np
import pytest

from grop_drake.trials.trial import FailureReason, TrialWorld, facing_heading, run_trial
from grop_drake.world.camera import TopDownRenderer
from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import (
    CLUTTER_RADII,
    Environment,
    TabletopItem,
    _side_slot_xs,
    make_environment,
)

FAMILY = "banquet_tabletop"


def _kinds(env, kind):
    return [t for t in env.tabletop if t.kind == kind]


def test_default_world_has_no_clutter_and_unchanged_json():
    env = make_environment(LoadScenario(), 3)
    assert env.tabletop == ()
    assert "tabletop" not in json.loads(env.to_json())


def test_family_clutter_same_chairs_and_round_trip():
    s = LoadScenario(scenario_name=FAMILY)
    envs = [make_environment(s, k) for k in range(6)]
    default = LoadScenario()
    for k, env in enumerate(envs):
        # Its own seed stream: the chairs are the default world's chairs of the same seed.
        assert env.chairs == make_environment(default, k).chairs
        assert Environment.from_dict(json.loads(env.to_json())) == env
        lo, hi = s.tabletop.centrepieces
        assert lo <= len(_kinds(env, "centrepiece")) <= hi
        for item in env.tabletop:
            assert env.table.contains_xy(np.array([item.x, item.y]), CLUTTER_RADII[item.kind])
    glasses = sum(len(_kinds(e, "glass")) for e in envs)
    slots = 2 * len(_side_slot_xs(envs[0].table, s.environment.seat_pitch)) * len(envs)
    # 80 % of the place settings (binomial; 96 slots: far outside 3 sigma otherwise).
    assert 0.65 * slots < glasses < 0.95 * slots
    assert make_environment(s, 1) != make_environment(s, 2)


def _override(text):
    return LoadScenario(scenario_name=FAMILY, scenario_text=text)


def test_every_tabletop_parameter_moves_the_clutter():
    env = make_environment(_override("{tabletop: {glass_probability: 0.0}}"), 5)
    assert not _kinds(env, "glass") and _kinds(env, "centrepiece")
    env = make_environment(_override("{tabletop: {centrepieces: [0, 0]}}"), 5)
    assert _kinds(env, "glass") and not _kinds(env, "centrepiece")
    env = make_environment(_override("{tabletop: {centrepieces: [3, 3]}}"), 5)
    assert len(_kinds(env, "centrepiece")) == 3
    s = _override("{tabletop: {glass_probability: 1.0, glass_along_range: [0.2, 0.2], "
                  "glass_edge_offset_range: [0.3, 0.3], centrepiece_jitter: 0.0}}")
    env = make_environment(s, 5)
    xs = _side_slot_xs(env.table, s.environment.seat_pitch)
    hy = env.table.half[1]
    for g in _kinds(env, "glass"):
        south = g.y < env.table.center[1]
        # The diner's right: +x on the south side, -x on the north side.
        assert np.min(np.abs(xs + (0.2 if south else -0.2) - g.x)) == pytest.approx(0.0)
        assert abs(g.y - env.table.center[1]) == pytest.approx(hy - 0.3)
    mids = 0.5 * (xs[:-1] + xs[1:])
    for c in _kinds(env, "centrepiece"):
        assert np.min(np.abs(mids - c.x)) == pytest.approx(0.0)
        assert c.y == pytest.approx(env.table.center[1])


@pytest.mark.parametrize("text, match", [
    ("{tabletop: {glass_probability: 1.5}}", "glass_probability"),
    ("{tabletop: {centrepieces: [3, 1]}}", "centrepieces"),
    ("{tabletop: {glass_along_range: [0.2, 0.1]}}", "glass_along_range"),
    ("{tabletop: {centrepiece_jitter: 0.5}}", "centrepiece_jitter"),
])
def test_bad_tabletop_parameters_name_the_field(text, match):
    with pytest.raises(ScenarioError, match=match):
        LoadScenario(scenario_text=text)
    with pytest.raises(ValueError, match="kind"):
        TabletopItem("spoon", 0.0, 0.0)


def _bare(env, items):
    return dataclasses.replace(env, chairs=(), tabletop=tuple(items))


def test_arm_checks_and_camera_see_the_clutter():
    s = LoadScenario(scenario_name=FAMILY)
    env = make_environment(s, 0)
    cx, cy = env.table.center
    target = np.array([cx + 0.3, cy - env.table.half[1] + 0.3, env.table.top_z])
    xy = np.array([target[0], cy - env.table.half[1] - 0.5])
    goal = np.array([*xy, facing_heading(xy, target)])
    clear, blocked = _bare(env, []), _bare(env, [TabletopItem("glass", target[0], target[1])])
    assert run_trial(TrialWorld(s, clear), target, goal, 0, noise=False).success
    out = run_trial(TrialWorld(s, blocked), target, goal, 0, noise=False)
    assert out.reason == FailureReason.UNREACHABLE
    # A glass 0.3 m along the edge does not block the place.
    aside = _bare(env, [TabletopItem("glass", target[0] + 0.3, target[1])])
    assert run_trial(TrialWorld(s, aside), target, goal, 0, noise=False).success
    a = TopDownRenderer(s, clear).render(target).astype(int)
    b = TopDownRenderer(s, _bare(env, [TabletopItem("centrepiece", target[0],
                                                    target[1])])).render(target).astype(int)
    changed = np.argwhere(np.abs(a - b).sum(axis=2) > 30)
    assert len(changed) > 0
    # Rows run along world x, columns along world y: the change is at the image centre.
    h, w = a.shape[:2]
    assert np.all(np.abs(changed[:, 0] - (h - 1) / 2) <= 3)
    assert np.all(np.abs(changed[:, 1] - (w - 1) / 2) <= 3)
    # And the occupancy map (the base's world) does not: clutter stands above the table top.
    assert np.array_equal(TrialWorld(s, clear).occupancy.occupied,
                          TrialWorld(s, blocked).occupancy.occupied)


def test_scene_drawing_shows_the_clutter():
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    from grop_drake.visualization.episode import draw_scene

    env = make_environment(LoadScenario(scenario_name=FAMILY), 2)
    ax = Figure().subplots()
    draw_scene(ax, env)
    circles = [p for p in ax.patches if isinstance(p, Circle)]
    assert len(circles) == len(env.tabletop) > 0
    assert sorted(c.radius for c in circles) == sorted(CLUTTER_RADII[t.kind]
                                                       for t in env.tabletop)
