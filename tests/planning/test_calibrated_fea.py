"""The Fea^t calibration wired into the planner (issue 20 item 4): ``grop_calibrated``'s U ranks
by ``g(Fea^t)``; every other method plans exactly as before; the calibration is found beside
its checkpoint, for its world, and nowhere else."""

import dataclasses
import math
import shutil

import numpy as np
import pytest

from grop_drake.evaluation.methods import get_method
from grop_drake.feasibility.calibration import (
    FeaCalibration,
    FeaCalibrationError,
    FeaCalibrationFile,
)
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.learning.fea_calibration import CheckpointCalibrations, truth_of, world_sha256
from grop_drake.planning.config import goal_rule_key
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario_io import LoadScenario, with_overrides
from grop_drake.world.scene import make_environment

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def setup(tiny_checkpoint, tmp_path_factory):
    """A copy of the tiny checkpoint, with and without a calibration file beside it."""
    scenario = LoadScenario()
    env = make_environment(scenario, 5)
    world = TrialWorld(scenario, env)
    folder = tmp_path_factory.mktemp("calibrated")
    plain = shutil.copy(tiny_checkpoint, folder / "plain.pt")
    calibrated = CheckpointRef.from_path(shutil.copy(tiny_checkpoint, folder / "fcn.pt"))
    return scenario, env, world, CheckpointRef.from_path(plain), calibrated


def _write(ref, scenario, x, y, rule=None, sha=None):
    rule = rule or goal_rule_key(get_method("grop_calibrated").planner.goals)
    g = FeaCalibration(rule, world_sha256(scenario), tuple(x), tuple(y))
    FeaCalibrationFile(sha or ref.sha256, (g,)).save(ref.fea_calibration_path)
    return g


def _plan(method, evaluator, world, scenario):
    config = get_method(method).planner
    return Grop(evaluator, CostModel.from_scenario(scenario), config, 3).plan(
        TaskDescription.for_targets(tuple(TARGETS)), LocationGeometry(world, TARGETS))


def test_the_calibration_is_found_beside_its_checkpoint(setup):
    scenario, env, _, _, ref = setup
    assert ref.fea_calibration_path == ref.path.with_name("fcn.fea_calibration.json")
    g = _write(ref, scenario, (0.0, 1.0), (0.1, 0.6))
    ev = FcnEvaluator.from_checkpoint(ref, scenario, env)
    assert ev.fea_calibration(g.goal_rule) == g
    with pytest.raises(FeaCalibrationError, match="no Fea.t calibration .* goal rule"):
        ev.fea_calibration(goal_rule_key(get_method("grop").planner.goals))


def test_only_the_method_that_asks_gets_calibrated_fea_and_its_u_uses_it(setup):
    scenario, env, world, plain, ref = setup
    g = _write(ref, scenario, (0.0, 0.5, 1.0), (0.05, 0.1, 0.3))  # strongly deflating
    with_file = FcnEvaluator.from_checkpoint(ref, scenario, env)
    without = FcnEvaluator.from_checkpoint(plain, scenario, env)
    sharp = _plan("grop_sharp", with_file, world, scenario)
    cal = _plan("grop_calibrated", with_file, world, scenario)
    # Every other method is bit-identical whether or not a calibration lies beside the
    # checkpoint (the file is never opened for them).
    for method in ("grop_sharp", "grop", "dvh", "fcn_planning", "grop_refined"):
        a, b = _plan(method, with_file, world, scenario), _plan(method, without, world, scenario)
        assert dict(a.side_feasibility) == dict(b.side_feasibility)
        assert [(s.index, s.U) for s in a.ranked] == [(s.index, s.U) for s in b.ranked]
    # Same goals (g comes after the goal), Fea^t = g(raw Fea^t) for every (target, side).
    for key, raw in sharp.side_feasibility.items():
        assert np.array_equal(cal.side_goals[key], sharp.side_goals[key])
        expected = g(raw) if sharp.side_goals[key] is not None else 0.0
        assert cal.side_feasibility[key] == pytest.approx(expected, abs=1e-12)
    assert any(abs(cal.side_feasibility[k] - v) > 0.1 for k, v in sharp.side_feasibility.items())
    # U = R F - C with that F, on every plan, and p* maximises it.
    R = get_method("grop_calibrated").planner.R
    for s in cal.ranked:
        for p in s.pairs:
            if p.is_unload:
                key = (p.pair.manipulate.target, p.pair.location.side)
                assert p.feasibility == cal.side_feasibility[key]
        assert pytest.approx(math.fsum(p.feasibility for p in s.pairs)) == s.F
        if math.isfinite(s.C):
            assert pytest.approx(R * s.F - s.C) == s.U
    # The ranking is the raw plans re-scored with g: calibrated p* is the argmax of that.
    rescored = {s.index: R * (s.F + sum(g(p.feasibility) - p.feasibility
                                        for p in s.pairs if p.is_unload)) - s.C
                for s in sharp.ranked if math.isfinite(s.C)}
    assert pytest.approx(max(rescored.values())) == cal.ranked[0].U
    assert rescored[cal.ranked[0].index] == pytest.approx(max(rescored.values()))
    assert cal.ranked[0].U < sharp.ranked[0].U - 1.0  # F deflated: U is not the raw one


def test_a_flat_calibration_leaves_u_to_the_cost(setup):
    """g constant: F is the same for every plan, so p* is the cheapest plan (with argmax goals)
    -- a planner that ignored g in U would keep grop_sharp's choice and its U."""
    scenario, env, world, _, ref = setup
    _write(ref, scenario, (0.0, 1.0), (0.5, 0.5))
    cal = _plan("grop_calibrated", FcnEvaluator.from_checkpoint(ref, scenario, env), world,
                scenario)
    finite = [s for s in cal.ranked if math.isfinite(s.C)]
    assert min(s.C for s in finite) == cal.ranked[0].C
    assert len({round(s.F, 9) for s in finite}) == 1


def test_a_planner_without_a_calibration_refuses_to_pretend(setup):
    scenario, env, world, plain, ref = setup
    uniform = UniformEvaluator.from_scenario(1.0, scenario)
    with pytest.raises(FeaCalibrationError, match="has no task-level calibration"):
        _plan("grop_calibrated", uniform, world, scenario)
    with pytest.raises(FeaCalibrationError, match="does not exist"):
        _plan("grop_calibrated", FcnEvaluator.from_checkpoint(plain, scenario, env), world,
              scenario)
    bare = FcnEvaluator(plain.load()[0], None, plain.load()[1]["image_geometry"])
    with pytest.raises(FeaCalibrationError, match="bare model"):
        _plan("grop_calibrated", bare, world, scenario)
    # A file fitted for another checkpoint is refused, not applied.
    _write(ref, scenario, (0.0, 1.0), (0.1, 0.6), sha="0" * 64)
    with pytest.raises(FeaCalibrationError, match="calibrates checkpoint sha256 000000"):
        _plan("grop_calibrated", FcnEvaluator.from_checkpoint(ref, scenario, env), world,
              scenario)


def test_the_world_key_is_the_scenario_family(setup):
    scenario = setup[0]
    key = world_sha256(scenario)
    # Cost-only sections (velocity, the baselines' radius, the simulated station) keep it ...
    assert world_sha256(with_overrides(scenario, {"navigation": {"velocity": 0.2},
                                                  "baselines": {"reach_radius": 1.05}})) == key
    # ... anything a trial's outcome depends on makes another family.
    for change in ({"noise": {"sigma_xy": 0.1}}, {"environment": {"max_chairs": 6}},
                   {"tabletop": {"glass_probability": 0.8}}):
        assert world_sha256(with_overrides(scenario, change)) != key
    assert world_sha256(dataclasses.replace(scenario)) == key
    # The judge whose truth it maps onto is part of it: physics is another family.
    assert world_sha256(scenario, "kinematic") == key
    assert world_sha256(scenario, "physics") != key


def test_a_calibration_fitted_against_one_judge_is_not_applied_under_the_other(setup):
    scenario, env, _, _, ref = setup
    rule = goal_rule_key(get_method("grop_calibrated").planner.goals)
    g = FeaCalibration(rule, world_sha256(scenario, "physics"), (0.0, 1.0), (0.2, 0.9))
    FeaCalibrationFile(ref.sha256, (g,)).save(ref.fea_calibration_path)
    assert CheckpointCalibrations(ref, scenario, "physics").get(rule) == g
    assert CheckpointCalibrations(ref, scenario).find(rule) is None
    with pytest.raises(FeaCalibrationError, match="no Fea.t calibration"):
        CheckpointCalibrations(ref, scenario, "kinematic").get(rule)
    assert truth_of("both") == truth_of("physics") == "physics"
    assert truth_of("kinematic") == "kinematic"


def test_the_optimising_search_scores_the_same_calibrated_pairs(setup):
    scenario, env, world, _, ref = setup
    _write(ref, scenario, (0.0, 0.5, 1.0), (0.05, 0.1, 0.3))
    ev = FcnEvaluator.from_checkpoint(ref, scenario, env)
    config = get_method("grop_calibrated").planner
    task = TaskDescription.for_targets(tuple(TARGETS))
    geometry = LocationGeometry(world, TARGETS)
    cost = CostModel.from_scenario(scenario)
    enum = Grop(ev, cost, config, 3).plan(task, geometry)
    opt = Grop(ev, cost, config.replace(search="optimize", plan_time_limit=None), 3).plan(
        task, geometry)
    assert pytest.approx(enum.ranked[0].U, abs=1e-9) == opt.ranked[0].U
    assert dict(opt.side_feasibility) == dict(enum.side_feasibility)


def test_the_description_names_the_switch_only_when_it_is_on():
    assert "calibrated_fea" not in get_method("grop_sharp").planner.to_json()
    assert get_method("grop_calibrated").planner.to_json()["calibrated_fea"] is True
    with pytest.raises(ValueError, match="calibrated_fea"):
        get_method("grop_sharp").planner.replace(calibrated_fea="yes")


def test_a_study_of_an_uncalibrated_checkpoint_stops_before_its_folder(setup, tmp_path,
                                                                       capsys):
    from experiments import fig3_methods

    plain = setup[3]
    out = tmp_path / "run"
    rc = fig3_methods.main(["--out", str(out), "--num_tasks", "3", "--num_envs", "1",
                            "--checkpoint", str(plain.path), "--methods", "grop_calibrated",
                            "--executor", "serial", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "no Fea^t calibration" in err[0]
    assert not out.exists()


@pytest.mark.parametrize("family,stem", [(None, "fcn_small"),
                                         ("banquet_tabletop", "fcn_tabletop"),
                                         ("banquet_guests", "fcn_guests")])
def test_the_shipped_checkpoint_has_its_calibration_for_its_world(family, stem):
    """grop_calibrated runs out of the box in every shipped world family: the shipped file
    belongs to the family's shipped checkpoint, holds that world's entry for its goal rule, was
    fitted on calibration seeds only, and is monotone."""
    from grop_drake.evaluation.tasks import MIN_ROOT_SEED
    from grop_drake.learning.fea_calibration import CheckpointCalibrations

    scenario = LoadScenario(scenario_name=family)
    calibrations = CheckpointCalibrations(CheckpointRef.shipped(scenario), scenario)
    g = calibrations.get(goal_rule_key(get_method("grop_calibrated").planner.goals))
    assert calibrations.path.name == f"{stem}.fea_calibration.json"
    assert g.fit.root_seed >= MIN_ROOT_SEED and g.fit.source.startswith("goal_rivals/calibrate")
    assert all(np.diff(g.y) >= 0) and g.fit.pairs >= 100
