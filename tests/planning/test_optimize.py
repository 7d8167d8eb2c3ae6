"""GROP and its baselines with ``search="optimize"`` against Algorithm 1's enumeration.

Both searches run on the same world, evaluator and seed; the enumerating planner scores every
satisficing plan, the optimising one only the plans clingo's search returns. For every method
p* must have the same objective value (within the stated integer-scaling error); methods that
break ties in planner order (GROP, PETLON, FCN-Planning) must return the same plan unless two
plans tie within that error. The >= 100-task version is marked slow.
"""

import math

import numpy as np
import pytest

from grop_drake.evaluation.methods import METHODS, Psi
from grop_drake.planning.config import PlannerConfig
from grop_drake.planning.costs import CostModel
from grop_drake.planning.evaluators import FcnEvaluator, UniformEvaluator
from grop_drake.planning.grop import Grop
from grop_drake.planning.locations import LocationGeometry
from grop_drake.planning.optimize import SECONDS_SCALE, plan_weights
from grop_drake.task_planning import TaskDescription
from grop_drake.trials.trial import TrialWorld
from grop_drake.world.scenario_io import LoadScenario
from grop_drake.world.scene import make_environment, sample_targets

#: Every open-loop method (the closed loop re-plans with the same machinery; grop_calibrated,
#: which needs a calibrated checkpoint, scores its pairs through the same session: its
#: search is grop_sharp's).
OPEN_LOOP = [n for n, m in METHODS.items() if not m.closed_loop and m.psi is not Psi.ORACLE
             and not m.planner.calibrated_fea]


@pytest.fixture(scope="module")
def scenario():
    return LoadScenario()


class _Env:
    """One environment's world, FCN evaluator and uniform evaluator."""

    def __init__(self, scenario, checkpoint, seed):
        self.env = make_environment(scenario, seed)
        self.world = TrialWorld(scenario, self.env)
        self.fcn = FcnEvaluator.from_checkpoint(checkpoint, scenario, self.env)
        self.uniform = UniformEvaluator(1.0, self.fcn.image_geometry)
        self.cost_model = CostModel.from_scenario(scenario)


@pytest.fixture(scope="module")
def envs(scenario, tiny_checkpoint):
    return {}


def _env(envs, scenario, checkpoint, seed) -> _Env:
    if seed not in envs:
        envs[seed] = _Env(scenario, checkpoint, seed)
    return envs[seed]


def _targets(scenario, env, n, seed):
    pts = sorted(sample_targets(scenario, env.env, n, seed), key=lambda p: float(p[0]))
    return {f"t{i + 1}": p for i, p in enumerate(pts)}


def compare(env: _Env, targets, capacity, method: str, seed: int):
    """(enumerated result, optimised result) of ``method`` on one task."""
    m = METHODS[method]
    config = m.planner
    evaluator = env.fcn if m.uses_fcn else env.uniform
    task = TaskDescription.for_targets(tuple(targets), capacity)
    geometry = LocationGeometry(env.world, targets)
    enum = Grop(evaluator, env.cost_model, config, seed).plan(task, geometry)
    opt = Grop(evaluator, env.cost_model,
               config.replace(search="optimize", plan_time_limit=None), seed).plan(task, geometry)
    return enum, opt


def check_equal(enum, opt, method):
    a, b = enum.ranked[0], opt.ranked[0]
    err = opt.search.scaling_error
    assert enum.search is None and opt.search.proved
    assert b.objective <= a.objective + 1e-9  # enumeration is the maximum over every plan
    assert b.objective >= a.objective - err, (method, a, b, err)
    assert opt.search.bound >= b.objective - 1e-9
    if METHODS[method].planner.tie_break == "first":
        assert a.plan == b.plan or abs(a.objective - b.objective) <= err, (method, a, b)
    # The optimiser's p* is scored exactly as enumeration scores it.
    same = [s for s in enum.ranked if s.plan == b.plan]
    assert len(same) == 1 and same[0].U == b.U and same[0].C == b.C


@pytest.mark.parametrize("method", OPEN_LOOP)
@pytest.mark.parametrize(("n", "capacity", "task_seed"), [(3, None, 0), (3, 2, 1), (4, None, 2)])
def test_optimize_returns_the_enumerated_optimum(envs, scenario, tiny_checkpoint, method, n,
                                                 capacity, task_seed):
    env = _env(envs, scenario, tiny_checkpoint, 4)
    targets = _targets(scenario, env, n, task_seed)
    check_equal(*compare(env, targets, capacity, method, seed=11 + task_seed), method)


@pytest.mark.slow
def test_optimize_equals_enumeration_on_100_random_tasks_for_every_method(envs, scenario,
                                                                         tiny_checkpoint):
    rng = np.random.default_rng(2222)
    for k in range(100):
        env = _env(envs, scenario, tiny_checkpoint, int(rng.integers(0, 4)))
        n = int(rng.integers(1, 6))
        # Capacity multiplies the plans (5 objects, K = 2: 65,280): enumerate up to 4 there.
        capacity = None if n == 5 else [None, 1, 2, 3][int(rng.integers(0, 4))]
        targets = _targets(scenario, env, n, 1000 + k)
        for method in OPEN_LOOP:
            check_equal(*compare(env, targets, capacity, method, seed=k), method)


def test_weights_are_the_scaled_terms_of_the_objective(envs, scenario, tiny_checkpoint):
    env = _env(envs, scenario, tiny_checkpoint, 4)
    targets = _targets(scenario, env, 2, 5)
    task = TaskDescription.for_targets(tuple(targets))
    geometry = LocationGeometry(env.world, targets)
    grop = Grop(env.fcn, env.cost_model, PlannerConfig(R=40.0), 0)
    result = grop.plan(task, geometry)
    from grop_drake.planning.grop import _Session

    session = _Session(grop, geometry, env.fcn)
    w, constant = plan_weights(task, session, "utility", 40.0, geometry.x_init)
    for (t, side), fea in result.side_feasibility.items():
        from grop_drake.task_planning import Location

        loc = Location.near(t, side)
        expected = (session.manip[(t, side)] - 40.0 * fea) * SECONDS_SCALE
        assert abs(w.unload[loc] - expected) <= 0.5
    assert constant == pytest.approx(2 * (40.0 - env.cost_model.load_cost()))
    w_cost, _ = plan_weights(task, session, "cost", 40.0, geometry.x_init)
    w_fea, _ = plan_weights(task, session, "feasibility", 40.0, geometry.x_init)
    assert w_cost.nav == w.nav and all(v == 0 for v in w_fea.nav.values())
    assert w.terms_per_plan == 8


def test_time_limit_and_search_are_wired(envs, scenario, tiny_checkpoint):
    env = _env(envs, scenario, tiny_checkpoint, 4)
    targets = _targets(scenario, env, 10, 3)
    task = TaskDescription.for_targets(tuple(targets), 4)
    geometry = LocationGeometry(env.world, targets)
    quick = Grop(env.fcn, env.cost_model,
                 PlannerConfig(search="optimize", plan_time_limit=0.0), 0).plan(task, geometry)
    assert not quick.search.proved and quick.search.num_found == 1
    assert len(quick.ranked) == 1 and math.isfinite(quick.ranked[0].U)
    assert quick.search.bound >= quick.ranked[0].U
    longer = Grop(env.fcn, env.cost_model,
                  PlannerConfig(search="optimize", plan_time_limit=3.0), 0).plan(task, geometry)
    assert longer.search.num_found > 1 and longer.ranked[0].U > quick.ranked[0].U
    with pytest.raises(ValueError, match="sum"):
        PlannerConfig(search="optimize", feasibility_combination="product")
    with pytest.raises(ValueError, match="search"):
        PlannerConfig(search="greedy")
    assert "search" not in PlannerConfig().to_json()
    assert PlannerConfig(search="optimize").to_json()["search"] == "optimize"
    # optimize runs the exact solver where it applies (this plain whole-table task), clingo
    # runs clingo's anytime search on the very same task; neither beats the proven optimum.
    assert longer.search.solver == "set_partition" and longer.search.proved
    clingo = Grop(env.fcn, env.cost_model,
                  PlannerConfig(search="clingo", plan_time_limit=1.0), 0).plan(task, geometry)
    assert clingo.search.solver == "clingo"
    utility, best = clingo.ranked[0].U, longer.ranked[0].U + longer.search.scaling_error
    assert utility <= best
    with pytest.raises(ValueError, match="sum"):
        PlannerConfig(search="clingo", feasibility_combination="product")
