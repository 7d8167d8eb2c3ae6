"""The exact whole-table solver: equal to clingo run to proof, its plans in clingo's plan set."""

import dataclasses
import math

import numpy as np
import pytest

from grop_drake.task_planning import TaskDescription
from grop_drake.task_planning.exact import (
    applies,
    route_plan,
    solve_exact,
    trip_columns,
    verify_plan,
)
from grop_drake.task_planning.optimizer import OptimizingTaskPlanner, PlanWeights
from grop_drake.task_planning.symbols import ActionPair, Load, Location, TaskPlan


def _locations(task):
    return [*task.loading_locations()] + [Location.near(task.goals[o], s)
                                          for o in task.objects_to_unload()
                                          for s in task.free_sides(task.goals[o])]


def _random_weights(task, rng) -> PlanWeights:
    locs = _locations(task)
    return PlanWeights({b: int(rng.integers(-500, 500)) for b in locs if b.kind == "near"},
                       {b: int(rng.integers(0, 1000)) for b in locs},
                       {(a, b): int(rng.integers(0, 1000)) for a in locs for b in locs
                        if a != b}, terms_per_plan=1)


def _task(n, capacity):
    return TaskDescription.for_targets(tuple(f"t{i}" for i in range(1, n + 1)),
                                       capacity=capacity)


@pytest.mark.parametrize(("n", "capacity"), [(1, None), (2, 1), (3, 1), (3, 2), (4, 2),
                                             (4, 3), (4, None), (5, 2), (5, None)])
def test_equals_clingo_run_to_proof(n, capacity):
    task = _task(n, capacity)
    rng = np.random.default_rng([n, capacity or 0])
    clingo_search = OptimizingTaskPlanner(None, exact=False)
    for _ in range(2):
        weights = _random_weights(task, rng)
        assert applies(task, weights)
        reference = clingo_search.optimize(task, weights)
        assert reference.proved and reference.solver == "clingo"
        exact = solve_exact(task, weights)  # verified by clingo inside
        assert exact.cost == reference.best.cost == weights.cost(exact.plan)
        assert exact.lp_bound <= exact.cost + 1e-6
        # With the greedy tour as incumbent (reduced-cost fixing): the same optimum.
        assert solve_exact(task, weights, reference.found[0].plan).cost == exact.cost


def test_returning_only_to_load_is_part_of_the_model():
    """Drives back to the loading side cost 1, between targets 1000: three single trips
    would cost 5, but greedy loading fills the hand first, so the robot may come back only
    once (load, unload, back, load the third, two unloads)."""
    task = _task(3, 2)
    locs = _locations(task)
    loading = task.loading_locations()[0]
    nav = {(a, b): (1 if loading in (a, b) else 1000) for a in locs for b in locs if a != b}
    weights = PlanWeights({}, {b: 0 for b in locs}, nav, terms_per_plan=1)
    exact = solve_exact(task, weights)
    assert exact.cost == 1 + 1 + 1 + 1000
    assert exact.cost == OptimizingTaskPlanner(None, exact=False).optimize(task,
                                                                          weights).best.cost


def test_columns_are_each_subsets_cheapest_trip():
    task = _task(3, 3)
    weights = _random_weights(task, np.random.default_rng(7))
    columns = trip_columns(task, weights)
    assert len(columns) == 2 * (3 + 3 + 1)  # every subset, closed and open
    loading = task.loading_locations()[0]
    for col in columns:
        route = [loading, *col.stops] + ([] if col.open else [loading])
        cost = sum(weights.nav[(a, b)] for a, b in zip(route[:-1], route[1:], strict=True))
        assert col.cost == cost + sum(weights.unload.get(b, 0) for b in col.stops)
    # A closed trip over all three, mapped to a plan, is a plan of clingo's set.
    full = [c for c in columns if len(c.stops) == 3 and c.open]
    assert verify_plan(task, route_plan(task, full))


def test_verify_rejects_what_the_domain_forbids():
    task = _task(2, 2)
    weights = _random_weights(task, np.random.default_rng(3))
    plan = solve_exact(task, weights).plan
    assert verify_plan(task, plan)
    first, second, *rest = plan.pairs
    assert isinstance(first.manipulate, Load) and isinstance(second.manipulate, Load)
    # The two loads of one visit out of name order: pruning.lp's canonical order forbids it.
    swapped = TaskPlan((ActionPair(first.navigate, second.manipulate),
                        ActionPair(second.navigate, first.manipulate), *rest))
    assert not verify_plan(task, swapped)
    assert verify_plan(task, swapped, canonical_visit_order=False)


def test_where_the_model_does_not_apply():
    weights = PlanWeights()
    task = _task(3, 2)
    assert applies(task, weights)
    # Two loading sides: which one a trip starts from depends on the trip before.
    two_sides = dataclasses.replace(task, loading_sides=("south", "east"))
    assert not applies(two_sides, weights)
    # The robot starting elsewhere than the start, or holding an object: not the plain task.
    assert not applies(dataclasses.replace(task, robot_start=task.loading_locations()[0]),
                       weights)
    # Too many subsets to enumerate: 48 targets, capacity 4; too long a programme: 12
    # targets without a capacity (16 with capacity 4 and 10 without are taken).
    assert not applies(_task(48, 4), weights)
    assert not applies(_task(12, None), weights)
    assert applies(_task(16, 4), weights) and applies(_task(10, None), weights)
    # A target with no side that has a goal.
    t1 = task.goals["o1"]
    blocked = PlanWeights(blocked=frozenset(Location.near(t1, s) for s in task.free_sides(t1)))
    assert not applies(task, blocked)


def test_the_planner_says_which_solver_ran_and_a_random_tie_break_searches():
    task = _task(4, 2)
    weights = _random_weights(task, np.random.default_rng(11))
    planner = OptimizingTaskPlanner(2.0)
    result = planner.optimize(task, weights)
    assert result.solver == "set_partition" and result.proved
    assert result.bound == result.best.cost
    assert result.found[0].cost >= result.best.cost  # the greedy tour first
    seeded = planner.optimize(task, weights, random_seed=3)
    assert seeded.solver == "clingo"
    assert not math.isnan(seeded.bound)
