"""The whole table solved exactly: set partitioning over trips, with a proof of optimality.

Under a sum of per-pair weights (:class:`~grop_drake.task_planning.optimizer.PlanWeights`) the
cost of a plan of the *plain* whole-table task -- the robot at ``start``, every object on the
loading table, one loading side, any two locations connected -- depends only on its route:
the drive to the loading side, then *trips*, each from the loading side through one side of
each of its targets, back to the loading side except the last one (loads are free and every
load after a visit's first is a ``stay``). Every route whose trips serve at most ``capacity``
targets is a plan of ``domain.lp`` + ``pruning.lp`` (:func:`route_plan` builds it: at each
visit the robot fills its hand with the objects needed soonest, so it leaves full or with
everything, as ``greedy_loading`` asks), and every plan has such a route. So the optimum is
a set-partitioning problem:

* **columns** (:func:`trip_columns`): for every subset of at most ``capacity`` targets, its
  cheapest order and sides as a closed trip (back to the loading side) and as the open last
  one -- a dynamic programme over subsets (Held-Karp with one side per target);
* **master**: every target in exactly one chosen trip, exactly one open trip; minimise the
  summed column costs (integers). Its LP relaxation is solved first (HiGHS through
  ``scipy.optimize``); a column in a plan cheaper than the incumbent (the greedy tour) has a
  reduced cost below ``incumbent - LP``, so the integer programme is solved on those columns
  only, and its optimum is the optimum of all columns (reduced-cost fixing): the
  certificate is the LP bound and the incumbent.

The plan is mapped back to the plan set by :func:`route_plan` and checked by clingo
(:func:`verify_plan`: the plan's atoms fixed, ``domain.lp`` + ``pruning.lp`` must accept it),
so the domain stays the single definition of what a plan is. Where the model does not apply
(:func:`applies`) the caller keeps clingo's optimisation.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import clingo
import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp
from scipy.sparse import csc_matrix

from grop_drake.task_planning.description import TaskDescription
from grop_drake.task_planning.planner import _PROGRAM_DIR, _PROGRAM_FILES, TaskPlanner, _log_clingo
from grop_drake.task_planning.symbols import (
    ActionPair,
    Load,
    Location,
    Navigate,
    TaskPlan,
    Unload,
)

__all__ = ["MAX_COLUMNS", "MAX_DP_STEPS", "ExactResult", "TripColumn", "applies", "route_plan",
           "solve_exact", "trip_columns", "verify_plan"]

#: Most target subsets the column enumeration takes on (beyond it: clingo's search). n = 16,
#: K = 4 has 2,516 subsets; n = 48, K = 4 has 213,052.
MAX_COLUMNS = 20_000
#: Most (subset, last, previous) steps of the dynamic programme, sum of C(n, k) k (k - 1)
#: over trip sizes k (times the sides squared): n = 16, K = 4 takes 25,440 (~0.15 s);
#: n = 12 unlimited 135,168 took 2.7 s, so it goes to clingo.
MAX_DP_STEPS = 50_000
#: The first pricing width, a fraction of the LP value (widened until the optimum is proven).
_FIRST_WIDTH = 0.005


@dataclass(frozen=True)
class TripColumn:
    """One trip: its targets' unload locations in order, open (the last trip) or closed."""

    stops: tuple[Location, ...]
    open: bool
    cost: int


@dataclass(frozen=True)
class ExactResult:
    """The exact solver's answer.

    Attributes:
        plan: The optimal plan (verified by clingo when asked).
        cost: Its integer cost; proven optimal.
        lp_bound: The LP relaxation's value (a lower bound on every plan's cost).
        columns: Columns enumerated; ``priced``: those the integer programme was solved on.
        seconds: Total time (columns, LP, integer programme, mapping back, verification).
    """

    plan: TaskPlan
    cost: int
    lp_bound: float
    columns: int
    priced: int
    seconds: float


def _subsets(n: int, capacity: int | None) -> int:
    k = n if capacity is None else min(n, capacity)
    return sum(math.comb(n, i) for i in range(1, k + 1))


def _dp_steps(n: int, capacity: int | None) -> int:
    k = n if capacity is None else min(n, capacity)
    return sum(math.comb(n, i) * i * (i - 1) for i in range(2, k + 1))


def applies(task: TaskDescription, weights) -> bool:
    """Whether the set-partitioning model is exact for ``task`` (see the module docstring)
    and small enough (:data:`MAX_COLUMNS`, :data:`MAX_DP_STEPS`)."""
    movable = task.objects_to_load()
    if (task.robot_start != Location.start() or task.connections is not None
            or len(task.loading_locations()) != 1
            or set(movable) != set(task.objects_to_unload()) or not movable):
        return False
    loading = task.loading_locations()[0]
    if loading in weights.blocked or loading in weights.blocked_first:
        return False
    for obj in movable:  # every target needs a side with a goal
        target = task.goals[obj]
        if not any(Location.near(target, s) not in weights.blocked
                   for s in task.free_sides(target)):
            return False
    n = len(movable)
    return _subsets(n, task.capacity) <= MAX_COLUMNS and _dp_steps(n, task.capacity) <= \
        MAX_DP_STEPS


def trip_columns(task: TaskDescription, weights) -> list[TripColumn]:
    """Every subset's cheapest closed and open trip (dynamic programme over subsets)."""
    loading = task.loading_locations()[0]
    objs = sorted(task.objects_to_unload())
    sides = [[Location.near(task.goals[o], s) for s in task.free_sides(task.goals[o])
              if Location.near(task.goals[o], s) not in weights.blocked] for o in objs]
    n = len(objs)
    cap = n if task.capacity is None else min(n, task.capacity)
    blocked = weights.blocked_edges
    inf = math.inf

    def nav(a: Location, b: Location) -> float:
        if (a, b) in blocked:
            return inf
        return weights.nav.get((a, b), 0)

    # best[(mask, i, s)] = (cost, predecessor key): from the loading side through the targets
    # of mask, ending at target i's side s (unload weights included).
    best: dict[tuple[int, int, int], tuple[float, tuple | None]] = {}
    for i in range(n):
        for s, b in enumerate(sides[i]):
            best[(1 << i, i, s)] = (nav(loading, b) + weights.unload.get(b, 0), None)
    by_size = [[] for _ in range(cap + 1)]
    for size in range(1, cap + 1):
        for combo in itertools.combinations(range(n), size):
            by_size[size].append(sum(1 << i for i in combo))
    for size in range(2, cap + 1):
        for mask in by_size[size]:
            members = [i for i in range(n) if mask >> i & 1]
            for i in members:
                prev_mask = mask & ~(1 << i)
                for s, b in enumerate(sides[i]):
                    w = weights.unload.get(b, 0)
                    cand, arg = inf, None
                    for j in members:
                        if j == i:
                            continue
                        for t, a in enumerate(sides[j]):
                            c = best.get((prev_mask, j, t), (inf, None))[0] + nav(a, b)
                            if c < cand:
                                cand, arg = c, (prev_mask, j, t)
                    if cand < inf:
                        best[(mask, i, s)] = (cand + w, arg)

    def stops(key) -> tuple[Location, ...]:
        out = []
        while key is not None:
            _, i, s = key
            out.append(sides[i][s])
            key = best[key][1]
        return tuple(reversed(out))

    columns = []
    for size in range(1, cap + 1):
        for mask in by_size[size]:
            members = [i for i in range(n) if mask >> i & 1]
            ends = [(mask, i, s) for i in members for s in range(len(sides[i]))
                    if (mask, i, s) in best]
            if not ends:
                continue
            open_key = min(ends, key=lambda k: (best[k][0], k))
            closed_key = min(ends, key=lambda k: (best[k][0] + nav(sides[k[1]][k[2]], loading),
                                                  k))
            closed_cost = best[closed_key][0] + nav(sides[closed_key[1]][closed_key[2]], loading)
            if math.isfinite(best[open_key][0]):
                columns.append(TripColumn(stops(open_key), True, int(best[open_key][0])))
            if math.isfinite(closed_cost):
                columns.append(TripColumn(stops(closed_key), False, int(closed_cost)))
    return columns


def _master(columns: list[TripColumn], targets: list[str], capacity: int):
    """The set-partitioning rows -- one per target (covered once), one for the open trip --
    and the rows of ``greedy_loading``: the robot returns to the loading side only to load,
    and it leaves it full or with everything, so (with the closed trips in increasing size)
    the last visit loads something only if the open trip and the largest closed trip
    together exceed ``capacity``. Per open size ``k < capacity``: the open trips of size
    ``k`` need a closed trip of size ``>= capacity + 1 - k`` (or none at all, when the open
    trip serves every target)."""
    n = len(targets)
    row = {t: k for k, t in enumerate(targets)}
    rows, cols = [], []
    for c, col in enumerate(columns):
        for stop in col.stops:
            rows.append(row[stop.target])
            cols.append(c)
        if col.open:
            rows.append(n)
            cols.append(c)
    A_eq = csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(n + 1, len(columns)))
    ub_rows, ub_cols, ub_vals = [], [], []
    sizes = list(range(1, min(capacity, n)))  # an open trip of n serves everything
    for r, k in enumerate(sizes):
        for c, col in enumerate(columns):
            size = len(col.stops)
            if col.open and size == k:
                ub_rows.append(r)
                ub_cols.append(c)
                ub_vals.append(1.0)
            elif not col.open and size >= capacity + 1 - k:
                ub_rows.append(r)
                ub_cols.append(c)
                ub_vals.append(-1.0)
    A_ub = csc_matrix((ub_vals, (ub_rows, ub_cols)), shape=(len(sizes), len(columns)))
    return A_eq, np.ones(n + 1), A_ub, np.zeros(len(sizes))


def solve_exact(task: TaskDescription, weights, incumbent: TaskPlan | None = None, *,
                verify: bool = True) -> ExactResult:
    """The optimum of ``task`` under ``weights`` (:func:`applies` must hold).

    Args:
        incumbent: A known plan (the greedy tour): its cost caps the pricing width, and it
            is the answer when nothing cheaper exists.
        verify: Check the plan with clingo (:func:`verify_plan`).
    """
    t0 = time.perf_counter()
    loading = task.loading_locations()[0]
    constant = weights.first_nav.get(loading, 0)
    columns = trip_columns(task, weights)
    targets = sorted({task.goals[o] for o in task.objects_to_unload()})
    capacity = len(targets) if task.capacity is None else task.capacity
    A_eq, b_eq, A_ub, b_ub = _master(columns, targets, capacity)
    cost = np.array([c.cost for c in columns], dtype=float)
    # x <= 1 is implied by the cover rows; without it the reduced costs below are complete.
    lp = linprog(cost, A_eq=A_eq, b_eq=b_eq, A_ub=A_ub if A_ub.shape[0] else None,
                 b_ub=b_ub if A_ub.shape[0] else None, bounds=(0, None), method="highs")
    if lp.status != 0:
        raise RuntimeError(f"the trip master's LP failed: {lp.message}")
    lp_value = float(lp.fun)
    # For every feasible x, z(x) >= z_LP + rc . x with rc >= 0 at the LP optimum: a plan that
    # uses a column of reduced cost above d costs more than z_LP + d. So the integer
    # programme on the columns with rc <= d, if its optimum z_d is within d of z_LP, is the
    # optimum of all columns; else d widens to z_d - z_LP (then it is proven), or doubles
    # where no partition uses only those columns.
    reduced = cost - A_eq.T @ np.asarray(lp.eqlin.marginals, dtype=float)
    if A_ub.shape[0]:
        reduced -= A_ub.T @ np.asarray(lp.ineqlin.marginals, dtype=float)
    cap = math.inf if incumbent is None else (weights.cost(incumbent) - constant) - lp_value
    width = min(cap, max(1.0, _FIRST_WIDTH * abs(lp_value)))
    while True:
        keep = np.flatnonzero(reduced <= width + 1e-6)
        res = _integer_master(cost, A_eq, b_eq, A_ub, b_ub, keep)
        if (res is not None and res.fun - lp_value <= width + 1e-6) or width >= cap:
            break
        # Infeasible on these columns: twice as wide (the cap takes nearly every column and
        # was measured 1.0-1.5 s of integer programme where twice the width took 0.02 s).
        width = min(cap, 2.0 * width) if res is None else min(cap, float(res.fun) - lp_value)
    if res is None or (incumbent is not None
                       and constant + res.fun >= weights.cost(incumbent) - 1e-6):
        if incumbent is None:
            raise RuntimeError("the trip master has no integer solution")
        plan, total = incumbent, weights.cost(incumbent)  # nothing cheaper exists
    else:
        chosen = [columns[int(keep[k])] for k in np.flatnonzero(res.x > 0.5)]
        total = constant + int(round(sum(c.cost for c in chosen)))
        plan = route_plan(task, chosen)
        if weights.cost(plan) != total:
            raise AssertionError(f"the mapped plan costs {weights.cost(plan)}, the trips "
                                 f"{total}")
    if verify and not verify_plan(task, plan):
        raise AssertionError("clingo rejects the exact solver's plan")
    return ExactResult(plan, total, constant + lp_value, len(columns), len(keep),
                       time.perf_counter() - t0)


def _integer_master(cost, A_eq, b_eq, A_ub, b_ub, keep):
    """The master as an integer programme on the columns ``keep`` (None: infeasible)."""
    if not len(keep):
        return None
    constraints = [LinearConstraint(A_eq[:, keep], b_eq, b_eq)]
    if A_ub.shape[0]:
        constraints.append(LinearConstraint(A_ub[:, keep], -np.inf, b_ub))
    # HiGHS stops at a relative gap of 1e-4 by default (hundreds of units on costs of ~3e6):
    # a proof needs none (the absolute gap stays HiGHS's 1e-6, below the integer costs' 1).
    res = milp(cost[keep], constraints=constraints, integrality=np.ones(len(keep)),
               bounds=Bounds(0, 1), options={"mip_rel_gap": 0.0})
    if res.status == 2:  # infeasible on these columns
        return None
    if res.status != 0 or res.x is None:
        raise RuntimeError(f"the trip master's integer programme failed: {res.message}")
    return res


def route_plan(task: TaskDescription, trips: list[TripColumn]) -> TaskPlan:
    """The plan that drives the trips' route: closed trips first in increasing size (the
    largest last: see :func:`_master`), the open one last; at each visit of the loading side
    the hand is filled with the objects needed soonest (loaded in name order), so it leaves
    full or with every object left."""
    loading = task.loading_locations()[0]
    owner = {task.goals[o]: o for o in task.objects_to_unload()}
    ordered = sorted((t for t in trips if not t.open),
                     key=lambda t: (len(t.stops), [s.sort_key() for s in t.stops]))
    ordered += [t for t in trips if t.open]
    sequence = [owner[s.target] for t in ordered for s in t.stops]
    capacity = task.capacity if task.capacity is not None else len(sequence)
    pairs, here, held, loaded = [], task.robot_start, set(), 0
    for trip in ordered:
        # Fill the hand: the next objects of the sequence not yet loaded, in name order.
        take = sequence[loaded:loaded + capacity - len(held)]
        loaded += len(take)
        for obj in sorted(take):
            pairs.append(ActionPair(Navigate(here, loading), Load(obj, loading)))
            here = loading
        held |= set(take)
        for stop in trip.stops:
            obj = owner[stop.target]
            if obj not in held:
                raise AssertionError(f"{obj} is not in hand on its trip")
            pairs.append(ActionPair(Navigate(here, stop), Unload(obj, stop, stop.target)))
            held.discard(obj)
            here = stop
    return TaskPlan(tuple(pairs))


def verify_plan(task: TaskDescription, plan: TaskPlan, *, canonical_visit_order: bool = True,
                greedy_loading: bool = True) -> bool:
    """Whether ``plan`` is a plan of ``domain.lp`` + ``pruning.lp`` for ``task`` (its
    manipulations fixed step by step; the program derives and checks the rest)."""
    planner = TaskPlanner(canonical_visit_order=canonical_visit_order,
                          greedy_loading=greedy_loading)
    ctl = clingo.Control(["--parallel-mode=1"], logger=_log_clingo)
    for name in _PROGRAM_FILES:
        ctl.load(str(_PROGRAM_DIR / name))
    fixed = []
    for t, pair in enumerate(plan.pairs, 1):
        m = pair.manipulate
        kind = "unload" if isinstance(m, Unload) else "load"
        fixed.append(f":- not {kind}({clingo.String(m.obj)},{pair.location.to_symbol()},{t}).")
    ctl.add("base", [], planner.facts(task) + "\n".join(fixed) + "\n")
    ctl.ground([("base", [])])
    return bool(ctl.solve().satisfiable)
