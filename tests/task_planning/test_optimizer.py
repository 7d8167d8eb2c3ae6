"""The optimising task planner against the enumerating one (grop_drake.task_planning.optimizer).

The reference is the enumerator: over every plan it returns, the cost under the same weights is
summed here in Python (an independent evaluation of the weak constraints), and the optimiser
must return a plan of that set with the minimum cost, proven.
"""

from __future__ import annotations

import itertools
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from grop_drake.task_planning import (
    IN_HAND,
    Location,
    TaskDescription,
    TaskPlan,
    TaskPlanner,
    Unload,
)
from grop_drake.task_planning.optimizer import (
    OptimizingTaskPlanner,
    PlanWeights,
    relaxation_bound,
)


def plan_cost(plan: TaskPlan, weights: PlanWeights) -> int:
    """The weak constraints of optimize.lp, evaluated in Python (independently of
    ``PlanWeights.cost``, which the test compares against it)."""
    cost = 0
    for i, pair in enumerate(plan.pairs):
        if isinstance(pair.manipulate, Unload):
            cost += weights.unload.get(pair.location, 0)
        nav = pair.navigate
        if not nav.is_stay:
            cost += (weights.first_nav.get(nav.dst, 0) if i == 0
                     else weights.nav.get((nav.src, nav.dst), 0))
    return cost


def random_task(rng: np.random.Generator) -> TaskDescription:
    n = int(rng.integers(1, 5))
    capacity = [None, 1, 2, 3][int(rng.integers(0, 4))]
    # Two loading sides multiply the plans (4 objects: ~1 min to enumerate): up to 3 objects.
    loading = ("south",) if n == 4 or rng.random() < 0.6 else ("south", "east")
    names = [f"t{i + 1}" for i in range(n)]
    objects = [f"o{i + 1}" for i in range(n)]
    places = {}
    start = "start"
    if n >= 2 and rng.random() < 0.3:  # mid-task, as when replanning: one object in hand
        places[objects[0]] = IN_HAND
        start = "loading(south)"
    return TaskDescription(objects=tuple(objects), goals=dict(zip(objects, names, strict=True)),
                           targets=tuple(names), loading_sides=loading, capacity=capacity,
                           object_locations=places, robot_start=start)


def random_weights(task: TaskDescription, rng: np.random.Generator) -> PlanWeights:
    locs = [*task.loading_locations(),
            *(Location.near(t, s) for t in task.targets for s in task.sides)]
    return PlanWeights(
        unload={b: int(rng.integers(-4000, 100)) for b in locs if b.kind == "near"},
        first_nav={b: int(rng.integers(0, 3000)) for b in locs},
        nav={(a, b): int(rng.integers(0, 3000)) for a, b in itertools.permutations(locs, 2)},
        terms_per_plan=2 * TaskPlanner.minimal_horizon(task))


@pytest.mark.parametrize("seed", range(30))
def test_optimum_equals_the_minimum_over_the_enumerated_plans(seed):
    rng = np.random.default_rng(seed)
    task = random_task(rng)
    weights = random_weights(task, rng)
    plans = TaskPlanner().plan(task)
    costs = [plan_cost(p, weights) for p in plans]
    result = OptimizingTaskPlanner(None).optimize(task, weights)
    assert result.proved
    assert result.best.plan in set(plans)
    assert result.best.cost == plan_cost(result.best.plan, weights) == min(costs)
    assert result.bound == min(costs)
    assert relaxation_bound(task, weights) <= min(costs)
    assert all(weights.cost(p) == c for p, c in zip(plans, costs, strict=True))
    # Improving plans really improve, and every one is a plan of the enumerated set.
    found = [f.cost for f in result.found]
    assert found == sorted(found, reverse=True)
    assert all(f.plan in set(plans) and f.cost == plan_cost(f.plan, weights)
               for f in result.found)


def test_blocked_locations_and_drives_are_avoided_and_lifted_only_when_unavoidable():
    task = TaskDescription.for_targets(("t1", "t2"))
    rng = np.random.default_rng(3)
    w = random_weights(task, rng)
    south1 = Location.near("t1", "south")
    best_free = OptimizingTaskPlanner(None).optimize(task, w).best.plan
    blocked = PlanWeights(w.unload, w.first_nav, w.nav, blocked=[south1],
                          blocked_edges=[(Location.loading("south"), Location.near("t2", "north"))],
                          terms_per_plan=w.terms_per_plan)
    result = OptimizingTaskPlanner(None).optimize(task, blocked)
    used = {p.location for p in result.best.plan.pairs}
    assert south1 not in used and not result.relaxed
    assert all(not (p.navigate.src == Location.loading("south")
                    and p.navigate.dst == Location.near("t2", "north"))
               for p in result.best.plan.pairs)
    both = PlanWeights(w.unload, w.first_nav, w.nav,
                       blocked=[south1, Location.near("t1", "north")],
                       terms_per_plan=w.terms_per_plan)
    lifted = OptimizingTaskPlanner(None).optimize(task, both)
    assert lifted.relaxed and lifted.best.plan == best_free


def test_capacity_makes_trips_to_the_loading_table():
    task = TaskDescription.for_targets([f"t{i}" for i in range(1, 6)], capacity=2)
    w = random_weights(task, np.random.default_rng(0))
    plan = OptimizingTaskPlanner(None).optimize(task, w).best.plan
    arrivals = [p for p in plan.pairs if not p.navigate.is_stay
                and p.navigate.dst.kind == "loading"]
    assert len(arrivals) == 3  # 2 + 2 + 1 objects
    held = peak = 0
    for p in plan.pairs:
        held += 1 if not isinstance(p.manipulate, Unload) else -1
        peak = max(peak, held)
    assert peak == 2


def test_time_limit_returns_the_best_so_far_with_a_valid_bound():
    task = TaskDescription.for_targets([f"t{i}" for i in range(1, 13)], capacity=4)
    w = random_weights(task, np.random.default_rng(1))
    # clingo's anytime search (the exact solver, which the default planner runs here, is not
    # anytime: tests/task_planning/test_exact.py).
    result = OptimizingTaskPlanner(0.5, exact=False).optimize(task, w)
    # Grounding cannot be interrupted; the search after it can.
    assert result.found and result.seconds < 0.5 + result.ground_seconds + 0.5
    assert result.first_seconds < result.ground_seconds  # the greedy tour comes first
    assert not result.proved  # 12 objects, 4 per trip: not provable in half a second
    assert result.bound == relaxation_bound(task, w) <= result.best.cost
    assert result.best.cost == plan_cost(result.best.plan, w)
    longer = OptimizingTaskPlanner(2.0, exact=False).optimize(task, w)
    assert longer.best.cost <= result.best.cost
    exact = OptimizingTaskPlanner(0.5).optimize(task, w)
    assert exact.solver == "set_partition" and exact.proved
    assert exact.bound == exact.best.cost <= longer.best.cost
    assert exact.bound >= result.bound  # the proof is at least as strong as the relaxation


def test_random_seed_orders_the_search_but_not_the_optimum():
    task = TaskDescription.for_targets([f"t{i}" for i in range(1, 5)])
    zero = PlanWeights(terms_per_plan=8)  # Satisficing: every plan is optimal
    firsts = {OptimizingTaskPlanner(None).optimize(task, zero, seed).best.plan
              for seed in range(6)}
    assert len(firsts) > 1
    for seed in range(3):
        r = OptimizingTaskPlanner(None).optimize(task, zero, seed)
        assert r.proved and r.best.cost == 0 and len(r.found) == 1
    w = random_weights(task, np.random.default_rng(7))
    costs = {OptimizingTaskPlanner(None).optimize(task, w, seed).best.cost for seed in range(3)}
    assert costs == {min(plan_cost(p, w) for p in TaskPlanner().plan(task))}


def test_bad_arguments():
    with pytest.raises(ValueError, match="time_limit"):
        OptimizingTaskPlanner(-1.0)
    with pytest.raises(TypeError, match="int"):
        PlanWeights(unload={Location.near("t1", "south"): 1.5})
    with pytest.raises(ValueError, match=">= 0"):
        PlanWeights(nav={(Location.start(), Location.loading("south")): -1})


_SEARCH_FOREVER = """
import numpy as np, sys
from grop_drake.lifecycle import sigterm_raises
from grop_drake.task_planning import TaskDescription
from grop_drake.task_planning.optimizer import OptimizingTaskPlanner
sys.path.insert(0, sys.argv[1])
from test_optimizer import random_weights
task = TaskDescription.for_targets([f"t{i}" for i in range(1, 15)], capacity=4)
w = random_weights(task, np.random.default_rng(1))
print("searching", flush=True)
with sigterm_raises():
    OptimizingTaskPlanner(None, exact=False).optimize(task, w)
"""


@pytest.mark.slow
def test_sigterm_stops_a_search_without_a_time_limit(tmp_path):
    """Before: one blocking wait on clingo's search ignored SIGTERM until the budget ran out."""
    proc = subprocess.Popen([sys.executable, "-c", _SEARCH_FOREVER, str(Path(__file__).parent)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "searching"
    time.sleep(2.0)  # grounding done, the search under way
    sent = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=10)
    assert time.perf_counter() - sent < 2.0
    assert proc.returncode != 0 and "Terminated" in proc.stderr.read()
