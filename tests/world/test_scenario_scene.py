"""Scenario loading, environment generation and bad scenario input."""

import math

import numpy as np
import pytest

from grop_drake.world.scenario import ScenarioError
from grop_drake.world.scenario_io import LoadScenario, dump_scenario, scenario_fingerprint
from grop_drake.world.scene import make_environment, sample_targets, validate_target


def test_default_scenario_loads_with_directives():
    s = LoadScenario()
    assert len(s.directives) == 1
    assert s.label_grid.cols == 24 and s.label_grid.rows == 8
    assert s.camera.width == 64 and s.camera.height == 32


def test_named_variant_and_text_override_layer():
    s = LoadScenario(scenario_name="banquet_people", scenario_text="{noise: {sigma_xy: 0.07}}")
    assert s.environment.people_probability == pytest.approx(0.4)
    assert s.noise.sigma_xy == pytest.approx(0.07)


def test_dump_round_trips():
    s = LoadScenario(scenario_text="{noise: {sigma_theta: 0.2}}")
    text = dump_scenario(s)
    s2 = LoadScenario(scenario_text=text)
    assert scenario_fingerprint(s) == scenario_fingerprint(s2)


@pytest.mark.parametrize("text, match", [
    ("{bogus_key: 1}", "bogus_key"),
    ("{noise: {sigma: 0.1}}", "sigma"),
    ("{noise: {kind: uniformish}}", "noise.kind"),
    ("{room: [1, 0, 0, 1]}", "room"),
    ("{environment: {min_chairs: 5, max_chairs: 2}}", "min_chairs"),
    ("{robot_start: [0, .nan, 0]}", "robot_start"),
])
def test_bad_scenario_text_names_the_problem(text, match):
    with pytest.raises(ScenarioError, match=match):
        LoadScenario(scenario_text=text)


def test_unknown_scenario_name_and_file():
    with pytest.raises(ScenarioError, match="no_such"):
        LoadScenario(scenario_name="no_such")
    with pytest.raises(ScenarioError, match="not found"):
        LoadScenario(filename="does/not/exist.scenarios.yaml")


def test_environment_is_deterministic_and_seed_dependent():
    s = LoadScenario()
    a, b, c = make_environment(s, 7), make_environment(s, 7), make_environment(s, 8)
    assert a == b
    assert a != c
    p = s.environment
    for env in (a, c):
        assert p.min_chairs <= len(env.chairs) <= p.max_chairs
        for chair in env.chairs:
            # Chairs stand outside the (skirted) table, at most the gap range away.
            dx = max(abs(chair.x) - env.table.half[0], 0.0)
            dy = max(abs(chair.y) - env.table.half[1], 0.0)
            assert math.hypot(dx, dy) >= p.edge_gap_range[0] - p.along_jitter - 1e-9
    assert np.array_equal(sample_targets(s, a, 5, 1), sample_targets(s, b, 5, 1))


def test_people_only_when_asked():
    s = LoadScenario()
    assert not any(c.occupied for c in make_environment(s, 3).chairs)
    sp = LoadScenario(scenario_name="banquet_people")
    envs = [make_environment(sp, k) for k in range(5)]
    assert any(c.occupied for e in envs for c in e.chairs)


def test_environment_dict_round_trip():
    env = make_environment(LoadScenario(scenario_name="banquet_people"), 4)
    from grop_drake.world.scene import Environment

    assert Environment.from_dict(env.to_dict()) == env


def test_targets_on_table_and_validation():
    scenario = LoadScenario()
    env = make_environment(scenario, 0)
    for t in sample_targets(scenario, env, 50, 0):
        validate_target(env, t, margin=0.099)
    with pytest.raises(ValueError, match="off the table"):
        validate_target(env, [0.0, 0.8])
    with pytest.raises(ValueError, match="NaN"):
        validate_target(env, [np.nan, 0.0])
