"""Tests that fail when a parameter is wired wrong (issue 19, part 5): each landing-noise
axis, each cost term, each verification step of the dataset's read path, the report's choice
of the baseline it compares against, and the density at which a motion is sampled for
collisions, each checked against an expectation computed independently of the code under
test (a moment of a Gaussian, a sum of durations, the manifest's own numbers, the largest
mean, the edge step of the scenario)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.report_claims import table1_claims
from grop_drake.dataset.store import DatasetError, load_dataset
from grop_drake.evaluation.methods import METHODS
from grop_drake.feasibility.image_geometry import geometry_from_scenario
from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.task_planning import TaskDescription
from grop_drake.trials import trial as trial_module
from grop_drake.trials.trial import TrialOutcome, TrialWorld
from grop_drake.world.robot import Q_CARRY
from grop_drake.world.scenario_io import LoadScenario, with_overrides
from grop_drake.world.scene import make_environment

TARGETS = {"t1": [-1.2, -0.1], "t2": [0.0, 0.1], "t3": [1.2, -0.05]}


@pytest.fixture(scope="module")
def world():
    scenario = with_overrides(LoadScenario(), {"manipulation": {"edge_step": 0.03}})
    return TrialWorld(scenario, make_environment(scenario, 5))


# ---------------------------------------------------------------- landing noise, per axis
@pytest.mark.parametrize("sigma_xy, sigma_theta", [(0.1, 0.3), (0.25, 0.02), (0.0, 0.2)])
def test_each_noise_axis_has_its_own_sigma_and_its_own_draw(sigma_xy, sigma_theta):
    """x' = x + e, e ~ N(0, diag(sigma_xy^2, sigma_xy^2, sigma_theta^2)): the sample moments
    of 20,000 landings (standard errors ~0.5 %) pin every axis's scale and that the axes
    are drawn independently (a shared draw correlates them)."""
    scenario = with_overrides(LoadScenario(), {"noise": {"sigma_xy": sigma_xy,
                                                         "sigma_theta": sigma_theta}})
    goal = np.array([0.5, -1.0, 1.2])
    rng = np.random.default_rng(0)
    e = np.array([trial_module.noisy_landing(goal, scenario, rng) for _ in range(20_000)])
    e -= goal
    want = np.array([sigma_xy, sigma_xy, sigma_theta])
    np.testing.assert_allclose(e.mean(axis=0), 0.0, atol=0.03 * max(want.max(), 1e-9))
    np.testing.assert_allclose(e.std(axis=0), want, rtol=0.03, atol=1e-12)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if want[i] > 0 and want[j] > 0:
            assert abs(np.corrcoef(e[:, i], e[:, j])[0, 1]) < 0.03, (i, j)
    off = with_overrides(scenario, {"noise": {"kind": "none"}})
    assert np.array_equal(trial_module.noisy_landing(goal, off, rng), goal)


# ---------------------------------------------------------------- cost terms
def test_each_cost_term_of_the_cost_model():
    cost = CostModel(velocity=0.4, manipulation="planned", unload_duration=3.0,
                     load_duration=7.0)
    assert cost.navigation_cost(2.0) == pytest.approx(5.0)  # metres / (m/s)
    assert cost.navigation_cost(math.inf) == math.inf
    assert cost.load_cost() == 7.0
    planned = TrialOutcome(True, trial_module.FailureReason.NONE, np.zeros(3), np.zeros(3),
                           arm_times=np.array([0.0, 1.0, 2.5]))
    failed = TrialOutcome(False, trial_module.FailureReason.BASE_COLLISION, np.zeros(3),
                          np.zeros(3))
    assert cost.unload_cost(planned) == pytest.approx(planned.arm_duration) != 3.0
    assert cost.unload_cost(failed) == cost.unload_cost(None) == 3.0
    constant = CostModel(velocity=0.4, manipulation="constant", unload_duration=3.0,
                         load_duration=7.0)
    assert constant.unload_cost(planned) == 3.0 and constant.load_cost() == 7.0
    free = CostModel(velocity=0.4, manipulation="none", unload_duration=3.0, load_duration=7.0)
    assert free.unload_cost(planned) == free.load_cost() == 0.0
    assert free.navigation_cost(2.0) == pytest.approx(5.0)
    scenario = with_overrides(LoadScenario(), {"navigation": {"velocity": 0.8}})
    assert CostModel.from_scenario(scenario).velocity == 0.8


def test_each_cost_term_reaches_every_plan(world):
    """Every plan's C is its drives at the model's velocity plus one load_duration per load
    and one unload_duration per unload (constant manipulation), recomputed here from the
    geometry's own distances."""
    geometry = LocationGeometry(world, TARGETS)
    cost = CostModel(velocity=0.5, manipulation="constant", unload_duration=3.0,
                     load_duration=7.0)
    image_geometry = geometry_from_scenario(world.scenario)[0]
    grop = Grop(UniformEvaluator(0.7, image_geometry), cost, PlannerConfig(), 0)
    result = grop.plan(TaskDescription.for_targets(tuple(TARGETS)), geometry)
    assert len(result.ranked) == 48
    for plan in result.ranked[:12]:
        x = world.start
        total = 0.0
        for p in plan.pairs:
            manip = 3.0 if p.is_unload else 7.0
            assert p.manip_cost == manip
            if p.pair.navigate.is_stay:
                assert p.nav_cost == 0.0
            else:
                drive = geometry.distance(x, p.goal) / 0.5
                assert p.nav_cost == pytest.approx(drive, rel=1e-9)
                x = p.goal
            total += p.nav_cost + manip
        assert total == pytest.approx(plan.C, rel=1e-9)


# ---------------------------------------------------------------- verification on reads
@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    return make_synthetic_dataset(tmp_path_factory.mktemp("syn") / "data",
                                  SyntheticConfig(num_envs=3, tasks_per_env=2, trials=5))


@pytest.mark.parametrize("damage, fragment", [
    ("bytes", "sha256 mismatch"),
    ("truncate", "bytes, manifest says"),
    ("env_index", "disagrees"),
    ("task_index", "disagrees"),
    ("trials", "disagrees"),
    ("grid", "disagrees"),
])
def test_every_verification_step_of_a_read(damage, fragment, small_dataset):
    """A dataset opened (and verified) once refuses a later read whose shard no longer
    matches: its bytes, its size, or any of (env, task, trials, grid) against the manifest."""
    dataset = load_dataset(small_dataset)
    dataset.task(1)  # a clean read first
    path = dataset.shard_paths[1]
    original = path.read_bytes()
    entry = dataset.manifest["shards"][1]
    try:
        if damage == "bytes":
            path.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))
        elif damage == "truncate":
            path.write_bytes(original[:-10])
        elif damage in ("env_index", "task_index"):
            entry[damage] += 1
        elif damage == "trials":
            dataset.manifest["params"]["trials"] += 1
        else:
            dataset.manifest["params"]["grid"]["rows"] += 1
        with pytest.raises(DatasetError, match=fragment):
            dataset.task(1)
    finally:
        path.write_bytes(original)


# ---------------------------------------------------------------- the report's baseline
def _table1(petlon: float, dvh: float, vs_petlon: list[float], vs_dvh: list[float]) -> dict:
    def diff(ci):
        return {"mean": sum(ci) / 2, "ci95": ci}

    return {"methods": ["grop", "petlon", "dvh"], "velocities": [0.5],
            "by_method": {"petlon": {"0.5": {"completion_rate": petlon}},
                          "dvh": {"0.5": {"completion_rate": dvh}}},
            "paired_vs_baselines": {"grop": {"0.5": {
                "petlon": {"completion_rate": diff(vs_petlon)},
                "dvh": {"completion_rate": diff(vs_dvh)}}}}}


@pytest.mark.parametrize("petlon, dvh, answer, against", [
    (0.3, 0.6, "**no**", "dvh"),   # the best baseline is DVH: GROP loses to it
    (0.6, 0.3, "yes", "petlon"),              # the best is PETLON: GROP beats it
])
def test_the_report_compares_against_the_best_baseline(petlon, dvh, answer, against):
    """"Highest completion" is answered against the baseline with the highest completion,
    whichever it is (GROP beats PETLON, loses to DVH here)."""
    rows = table1_claims(_table1(petlon, dvh, vs_petlon=[0.1, 0.3], vs_dvh=[-0.3, -0.1]))
    row = next(r for r in rows if r[1] == METHODS["grop"].label)
    assert row[2] == answer
    assert f"vs {METHODS[against].label}" in row[3]


# ---------------------------------------------------------------- collision sampling density
def test_edges_are_sampled_at_the_scenarios_edge_step(world, monkeypatch):
    """Every straight arm motion is checked at configurations no farther apart than the
    scenario's ``manipulation.edge_step`` (rad), both ends included."""
    step = world.scenario.manipulation.edge_step
    assert world.checker.edge_step_size() == pytest.approx(step)
    q1 = world.q_full(np.array([0.0, -1.5, np.pi / 2]), Q_CARRY)
    q2 = q1.copy()
    q2[world.arm_indices] += np.array([0.4, -0.3, 0.2, 0.1, 0.0, 0.25])
    visited = []
    real = type(world.collision).config_free

    def spy(self, q):
        visited.append(np.asarray(q, dtype=float).copy())
        return real(self, q)

    monkeypatch.setattr(type(world.collision), "config_free", spy)
    assert world.collision.edge_free(q1, q2)  # a free edge: every sample is visited
    length = float(np.linalg.norm(q2 - q1))
    s = sorted(float(np.dot(q - q1, q2 - q1)) / length for q in visited)
    assert s[0] == pytest.approx(0.0, abs=1e-9) and s[-1] == pytest.approx(length)
    assert max(np.diff(s)) <= step + 1e-9
    assert len(visited) >= math.ceil(length / step) + 1
