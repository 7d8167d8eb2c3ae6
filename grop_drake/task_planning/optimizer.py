"""The optimising task planner: the best plan under a sum of per-pair weights, without enumeration.

:class:`TaskPlanner` enumerates every satisficing plan (``n! 2^n`` for ``n`` objects: 16
objects give 1.4e18). But the objective of every GROP method is a *sum over action pairs*
(Algorithm 1 lines 10 and 12: ``tmp_f += Fea^t``, ``tmp_c += Cst(a^n) + Cst(a^m)``), and each
pair's term depends only on the pair's location (the (target, side) unload) and on the
location it drives from. So the objective is a set of clingo weak constraints over the very
program the enumerator solves (``domain.lp`` + ``pruning.lp`` + ``optimize.lp``): the plans
are the same plans, clingo's branch-and-bound search returns them in order of improving cost,
and when the search space is exhausted the last one is proven optimal.

Weights are integers (clingo optimises integer sums); :class:`PlanWeights` holds them, the
caller scales and rounds its real-valued terms. With every term rounded to the nearest
multiple of ``1/scale`` the error of one term is at most ``0.5/scale``, a plan has at most
``terms`` weighted terms (:attr:`PlanWeights.terms_per_plan`), so the plan that is optimal for
the integer weights is within ``terms/scale`` of the real optimum (twice the per-plan error:
once for the returned plan, once for the true optimum).

Anytime: the first plan is a greedy tour built in Python (milliseconds; see
:func:`_initial_plan`), handed to clingo as its initial bound so that the search only looks
for strictly better plans; :meth:`OptimizingTaskPlanner.optimize` stops after ``time_limit``
seconds (without a tour, the first model is always awaited) and reports every improving
plan, whether the last one is proven optimal, and a lower bound on the cost of any plan
(:func:`relaxation_bound`: each unload at its cheapest side plus its cheapest incoming
drive, each necessary trip to the loading table at its cheapest incoming drive), so an
unproven answer still carries a certificate of how far from optimal it can be.

Where the plain whole-table model applies (the robot at the start, every object on the one
loading side's table, a complete graph: :func:`~grop_drake.task_planning.exact.applies`) and
no random tie break is asked for, :meth:`OptimizingTaskPlanner.optimize` solves it exactly by
set partitioning over trips instead (:mod:`~grop_drake.task_planning.exact`), proven optimal
with the plan checked by clingo; the result's ``solver`` says which ran.

The search heuristics (clingo's domain heuristic) only order the search, they never change
which plans exist or what they cost: first a complete greedy tour (trips of ``capacity``
objects; from the loading table, repeatedly the unload whose drive plus unload weight is
cheapest), then the same preferences step by step (``hpref``, ``hload``); for a seeded random
tie break, a seeded random permutation of the targets and sides instead.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Final

import clingo
import numpy as np

from grop_drake.task_planning.description import TaskDescription
from grop_drake.task_planning.exact import applies, solve_exact
from grop_drake.task_planning.planner import (
    _PROGRAM_DIR,
    _PROGRAM_FILES,
    TaskPlanner,
    _Decoder,
    _log_clingo,
)
from grop_drake.task_planning.symbols import (
    ActionPair,
    Load,
    Location,
    Navigate,
    TaskPlan,
    Unload,
    UnsatisfiableTaskError,
)

__all__ = ["FoundPlan", "OptimizationResult", "OptimizingTaskPlanner", "PlanWeights",
           "relaxation_bound"]

_OPTIMIZE_FILE: Final = "optimize.lp"
#: Heuristic levels span 1.._HEURISTIC_LEVELS (rank 0 = highest level).
_HEURISTIC_LEVELS: Final = 1000
#: Longest uninterruptible wait on clingo's search (s).
_WAIT_SLICE: Final = 0.1


@dataclass(frozen=True)
class PlanWeights:
    """Integer weights of the per-pair terms of the cost to minimise.

    Attributes:
        unload: Near location -> weight of unloading there (absent: 0).
        first_nav: Location -> weight of the first pair's drive from the initial pose there.
        nav: (from, to) -> weight of a later drive (absent: 0).
        blocked: Locations that have no goal pose (never used).
        blocked_first: Locations the initial pose cannot reach.
        blocked_edges: (from, to) drives that are impossible.
        terms_per_plan: Most weighted terms one plan sums (for the rounding bound).
    """

    unload: Mapping[Location, int] = field(default_factory=dict, hash=False)
    first_nav: Mapping[Location, int] = field(default_factory=dict, hash=False)
    nav: Mapping[tuple[Location, Location], int] = field(default_factory=dict, hash=False)
    blocked: frozenset[Location] = frozenset()
    blocked_first: frozenset[Location] = frozenset()
    blocked_edges: frozenset[tuple[Location, Location]] = frozenset()
    terms_per_plan: int = 0

    def __post_init__(self) -> None:
        for name in ("unload", "first_nav", "nav"):
            values = dict(getattr(self, name))
            for key, w in values.items():
                if isinstance(w, bool) or not isinstance(w, int | np.integer):
                    raise TypeError(f"PlanWeights.{name}[{key!r}] must be an int, got {w!r}")
            object.__setattr__(self, name, MappingProxyType({k: int(w)
                                                             for k, w in values.items()}))
        for name in ("blocked", "blocked_first", "blocked_edges"):
            object.__setattr__(self, name, frozenset(getattr(self, name)))
        if any(w < 0 for w in (*self.first_nav.values(), *self.nav.values())):
            raise ValueError("drive weights must be >= 0 (the relaxation bound needs it)")

    def facts(self) -> str:
        """The weights as ``optimize.lp`` facts."""
        lines = [f"unload_w({loc.to_symbol()},{w})." for loc, w in self.unload.items() if w]
        lines += [f"first_nav_w({loc.to_symbol()},{w})." for loc, w in self.first_nav.items()
                  if w]
        lines += [f"nav_w({a.to_symbol()},{b.to_symbol()},{w})."
                  for (a, b), w in self.nav.items() if w and a != b]
        lines += [f"blocked({loc.to_symbol()})." for loc in self.blocked]
        lines += [f"blocked_first({loc.to_symbol()})." for loc in self.blocked_first]
        lines += [f"blocked_edge({a.to_symbol()},{b.to_symbol()})."
                  for a, b in self.blocked_edges]
        return "\n".join(lines) + "\n"

    def cost(self, plan: TaskPlan) -> int:
        """The plan's integer cost (the weak constraints of ``optimize.lp``, in Python)."""
        total = 0
        for i, pair in enumerate(plan.pairs):
            if isinstance(pair.manipulate, Unload):
                total += self.unload.get(pair.location, 0)
            nav = pair.navigate
            if not nav.is_stay:
                total += (self.first_nav.get(nav.dst, 0) if i == 0
                          else self.nav.get((nav.src, nav.dst), 0))
        return total

    def allows(self, plan: TaskPlan) -> bool:
        """Whether the plan avoids every blocked location and drive."""
        for i, pair in enumerate(plan.pairs):
            nav = pair.navigate
            if pair.location in self.blocked:
                return False
            if not nav.is_stay and ((i == 0 and nav.dst in self.blocked_first)
                                    or (i > 0 and (nav.src, nav.dst) in self.blocked_edges)):
                return False
        return True

    def without_blocks(self) -> PlanWeights:
        """The same weights with no location or drive blocked."""
        return PlanWeights(self.unload, self.first_nav, self.nav,
                           terms_per_plan=self.terms_per_plan)


@dataclass(frozen=True)
class FoundPlan:
    """One improving model of the search.

    Attributes:
        plan: The task plan.
        cost: Its integer cost under the weights.
        seconds: When it was found (since the call began, grounding included).
    """

    plan: TaskPlan
    cost: int
    seconds: float


@dataclass(frozen=True)
class OptimizationResult:
    """What one :meth:`OptimizingTaskPlanner.optimize` call found.

    Attributes:
        found: The improving plans, in the order found (the last is the best).
        proved: The best plan is proven optimal (search exhausted or cost = bound).
        bound: A lower bound on the integer cost of every plan (equal to the best cost when
            proved).
        ground_seconds: Grounding time.
        seconds: Total time of the call.
        relaxed: Blocked locations had to be lifted (no plan avoids them: every plan has an
            infinite cost).
        solver: ``set_partition`` (:mod:`~grop_drake.task_planning.exact`: proven optimal,
            the plan checked by clingo) or ``clingo`` (its optimisation).
    """

    found: tuple[FoundPlan, ...]
    proved: bool
    bound: int
    ground_seconds: float
    seconds: float
    relaxed: bool = False
    solver: str = "clingo"

    @property
    def best(self) -> FoundPlan:
        return self.found[-1]

    @property
    def first_seconds(self) -> float:
        """Time to the first plan."""
        return self.found[0].seconds


def relaxation_bound(task: TaskDescription, weights: PlanWeights) -> int:
    """A lower bound on the integer cost of every plan of ``task`` (valid since drives >= 0).

    Each object still to be unloaded has its own target, so its unload happens at a location
    no other unload uses and needs a real drive into it (unless the robot starts there): at
    least its cheapest side's unload weight plus that side's cheapest incoming drive. Loading
    ``n`` objects with capacity ``K`` needs ``ceil(n / K)`` arrivals at the loading table (one
    fewer when the robot starts there), each at least the cheapest drive into a loading side.
    """
    start = task.robot_start
    locations = {b for _, b in weights.nav} | set(weights.first_nav) | set(weights.unload)

    def incoming(b: Location) -> int:
        if b == start:
            return 0
        first = [] if b in weights.blocked_first else [weights.first_nav.get(b, 0)]
        later = [weights.nav.get((a, b), 0) for a in locations | {start}
                 if a != b and (a, b) not in weights.blocked_edges and a not in weights.blocked]
        return min(first + later, default=0)

    total = 0
    for obj in task.objects_to_unload():
        target = task.goals[obj]
        sides = [Location.near(target, s) for s in task.free_sides(target)]
        options = [weights.unload.get(b, 0) + incoming(b) for b in sides
                   if b not in weights.blocked] or [weights.unload.get(b, 0) for b in sides]
        total += min(options)
    n_load = len(task.objects_to_load())
    if n_load:
        trips = 1 if task.capacity is None else math.ceil(n_load / task.capacity)
        if start.kind == "loading":
            trips -= 1
        total += trips * min(incoming(b) for b in task.loading_locations())
    return int(total)


class OptimizingTaskPlanner:
    """The best plan of a task under :class:`PlanWeights`, by clingo's optimisation.

    The plans considered are exactly those of :class:`TaskPlanner` with the same options
    (the same ``domain.lp`` and ``pruning.lp``; ``optimize.lp`` adds only weak constraints,
    the blocks of locations without goals, and a search heuristic).

    Args:
        time_limit: Seconds per call, grounding included (the first plan is always
            awaited); ``None``: until proven optimal.
        canonical_visit_order: As :class:`TaskPlanner`.
        greedy_loading: As :class:`TaskPlanner`.
        exact: Solve the plain whole-table task (where
            :func:`~grop_drake.task_planning.exact.applies`) by set partitioning, proven
            optimal, instead of clingo's search (a seeded random tie break and a zero time
            limit always search).
    """

    def __init__(self, time_limit: float | None = 2.0, *, canonical_visit_order: bool = True,
                 greedy_loading: bool = True, exact: bool = True) -> None:
        if time_limit is not None and not (math.isfinite(time_limit) and time_limit >= 0):
            raise ValueError(f"time_limit must be a finite number >= 0 or None, got "
                             f"{time_limit!r}")
        self.time_limit = time_limit
        # The set-partitioning model is exact for the plan set of the default options only.
        self.exact = bool(exact) and canonical_visit_order and greedy_loading
        self._planner = TaskPlanner(canonical_visit_order=canonical_visit_order,
                                    greedy_loading=greedy_loading)

    def __repr__(self) -> str:
        return f"OptimizingTaskPlanner(time_limit={self.time_limit})"

    def optimize(self, task: TaskDescription, weights: PlanWeights,
                 random_seed: int | None = None) -> OptimizationResult:
        """The best plan found within the time limit, with every improving plan before it.

        Args:
            task: The task.
            weights: The per-pair integer weights (the cost to minimise).
            random_seed: ``None``: the search tries the cheapest next unload first; an int:
                a seeded random order of targets and sides (a random choice among equally
                good plans, e.g. for a baseline that ignores cost).

        Raises:
            UnsatisfiableTaskError: the task has no plan at all.
        """
        t0 = time.perf_counter()
        # A zero budget asks for the greedy tour alone; any other runs the exact solver to
        # its proof (it cannot be interrupted; 0.6 s median at 16 objects, 4 per trip).
        if (random_seed is None and self.exact and self.time_limit != 0
                and applies(task, weights)):
            return self._solve_exact(task, weights, t0)
        result = self._solve(task, weights, random_seed, t0)
        if result is None:  # no plan avoids the blocked locations: every plan has cost inf
            result = self._solve(task, weights.without_blocks(), random_seed, t0, relaxed=True)
        if result is None:
            raise UnsatisfiableTaskError(f"unsatisfiable: no task plan within horizon "
                                         f"{TaskPlanner.minimal_horizon(task)}")
        return result

    def _solve_exact(self, task: TaskDescription, weights: PlanWeights,
                     t0: float) -> OptimizationResult:
        """The whole table by set partitioning (the greedy tour first, then the optimum)."""
        initial = _greedy_tour(task, weights)
        found = []
        if initial is not None and weights.allows(initial):
            found.append(FoundPlan(initial, weights.cost(initial), time.perf_counter() - t0))
        exact = solve_exact(task, weights, found[0].plan if found else None)
        if not found or exact.cost < found[0].cost:
            found.append(FoundPlan(exact.plan, exact.cost, time.perf_counter() - t0))
        return OptimizationResult(tuple(found), True, exact.cost, 0.0,
                                  time.perf_counter() - t0, solver="set_partition")

    def _solve(self, task: TaskDescription, weights: PlanWeights, random_seed: int | None,
               t0: float, relaxed: bool = False) -> OptimizationResult | None:
        # One thread (the machine's other core belongs to the other worker); the domain
        # heuristic reads optimize.lp's preferences; restarting after each model keeps the
        # search near the incumbent (16 objects, K = 4: better plans within 8 s on 3 of 3
        # synthetic tasks than without, BUILD-notes.md).
        ctl = clingo.Control(["--parallel-mode=1", "--heuristic=Domain", "--restart-on-model"],
                             logger=_log_clingo)
        for name in (*_PROGRAM_FILES, _OPTIMIZE_FILE):
            ctl.load(str(_PROGRAM_DIR / name))
        facts, initial = _heuristic_facts(task, weights, random_seed)
        bound = relaxation_bound(task, weights)
        found: list[FoundPlan] = []
        if initial is not None and weights.allows(initial):
            # The greedy tour is the first plan of the anytime search (milliseconds); clingo
            # then looks only for strictly cheaper ones (its initial bound), so "no model"
            # proves the tour optimal.
            found.append(FoundPlan(initial, weights.cost(initial), time.perf_counter() - t0))
            if found[0].cost <= bound:
                return OptimizationResult(tuple(found), True, found[0].cost, 0.0,
                                          time.perf_counter() - t0, relaxed)
            ctl.configuration.solve.opt_mode = f"opt,{found[0].cost - 1}"
        ctl.add("base", [], self._planner.facts(task) + weights.facts() + facts)
        ctl.ground([("base", [])])
        ground_seconds = time.perf_counter() - t0
        decode = _Decoder(task)
        proved_by_bound = False

        def on_model(model: clingo.Model) -> bool:
            nonlocal proved_by_bound
            cost = int(model.cost[0]) if model.cost else 0
            found.append(FoundPlan(decode(model.symbols(shown=True)), cost,
                                   time.perf_counter() - t0))
            proved_by_bound = cost <= bound
            return not proved_by_bound  # the bound is reached: nothing can be better

        deadline = math.inf if self.time_limit is None else t0 + self.time_limit
        with ctl.solve(on_model=on_model, async_=True) as handle:
            # Waits in short slices: Python runs signal handlers (Ctrl-C, SIGTERM) only
            # between them, and leaving the block cancels the search.
            done = handle.wait(0.0)
            while not done and time.perf_counter() < deadline:
                done = handle.wait(min(_WAIT_SLICE, deadline - time.perf_counter()))
            while not done and not found:  # anytime, but always with a plan
                done = handle.wait(0.01)
            if not done:
                handle.cancel()
            outcome = handle.get()
        if not found:
            return None
        exhausted = bool(outcome.exhausted) and done  # (UNSAT below the initial bound too)
        proved = proved_by_bound or exhausted
        best = found[-1].cost
        return OptimizationResult(tuple(found), proved, best if proved else min(bound, best),
                                  ground_seconds, time.perf_counter() - t0, relaxed)


def _heuristic_facts(task: TaskDescription, weights: PlanWeights,
                     random_seed: int | None) -> tuple[str, TaskPlan | None]:
    """``hpref(A,B,V)``: from location A, prefer unloading at B next (higher V first)."""
    near = _near_locations(task, weights)
    if not near:
        return "", None
    sources = {task.robot_start, *task.loading_locations(), *near}
    lines = []
    if random_seed is not None:
        # One seeded random order for every source: a random sequence of (target, side),
        # and the objects loaded in the order of their targets' first appearance in it.
        order = np.random.default_rng(np.random.SeedSequence((0x0B7A, int(random_seed)))) \
            .permutation(len(near))
        value = {near[int(k)]: _HEURISTIC_LEVELS - r for r, k in enumerate(order)}
        for a in sources:
            lines += [f"hpref({a.to_symbol()},{b.to_symbol()},{v})." for b, v in value.items()
                      if b != a]
        sequence = list(dict.fromkeys(near[int(k)].target for k in order))
        # Each target at its cheapest side, ties broken by the permutation (all sides tie
        # when nothing is weighted, e.g. Satisficing: a random side).
        rank = {near[int(k)]: r for r, k in enumerate(order)}
        best: dict[str, Location] = {}
        for b in near:
            key = (weights.unload.get(b, 0), rank[b])
            if b.target not in best or key < (weights.unload.get(best[b.target], 0),
                                              rank[best[b.target]]):
                best[b.target] = b
        near_of = list(best.values())
    else:
        for a in sources:
            ranked = sorted((b for b in near if b != a),
                            key=lambda b, a=a: (_drive(task, weights, a, b)
                                                + weights.unload.get(b, 0), b.sort_key()))
            lines += [f"hpref({a.to_symbol()},{b.to_symbol()},"
                      f"{max(1, _HEURISTIC_LEVELS - r)})." for r, b in enumerate(ranked)]
        sequence = _greedy_trips(task, weights, near)
        near_of = near
    owner = {task.goals[o]: o for o in task.objects_to_load() if o in task.goals}
    loads = [owner[t] for t in sequence if t in owner]
    lines += [f"hload({clingo.String(o)},{_HEURISTIC_LEVELS - r})." for r, o in enumerate(loads)]
    initial = _initial_plan(task, weights, near_of, sequence)
    for step, pair in enumerate(initial.pairs if initial is not None else (), 1):
        m = pair.manipulate
        kind = "hinit_unload" if isinstance(m, Unload) else "hinit_load"
        lines.append(f"{kind}({clingo.String(m.obj)},{pair.location.to_symbol()},{step}).")
    return "\n".join(lines) + "\n", initial


def _near_locations(task: TaskDescription, weights: PlanWeights) -> list[Location]:
    """The unload locations with a goal pose."""
    return [b for o in task.objects_to_unload() for s in task.free_sides(task.goals[o])
            if (b := Location.near(task.goals[o], s)) not in weights.blocked]


def _greedy_tour(task: TaskDescription, weights: PlanWeights) -> TaskPlan | None:
    """The cost-guided greedy tour as a plan (None where :func:`_initial_plan` gives none)."""
    near = _near_locations(task, weights)
    if not near:
        return None
    return _initial_plan(task, weights, near, _greedy_trips(task, weights, near))


def _initial_plan(task: TaskDescription, weights: PlanWeights, near: list[Location],
                  sequence: list[str]) -> TaskPlan | None:
    """The greedy tour as a complete plan (also ``hinit_*`` atoms) for the plain task (everything
    on the loading table, nothing in hand, robot at the start): trips of ``capacity`` objects
    in ``sequence``, each loaded in name order at the loading side cheapest to reach, each
    target unloaded at the side the tour chose. Other tasks get none (the preferences above
    still guide the search)."""
    movable = task.objects_to_load()
    if (task.robot_start != Location.start() or set(movable) != set(task.objects_to_unload())
            or not task.loading_locations() or task.connections is not None
            or len(sequence) != len(movable)):
        return None
    owner = {task.goals[o]: o for o in movable}
    here = task.robot_start
    capacity = task.capacity if task.capacity is not None else len(sequence)
    pairs = []
    for start in range(0, len(sequence), capacity):
        trip = sequence[start:start + capacity]
        loading = min(task.loading_locations(),
                      key=lambda b, a=here: (_drive(task, weights, a, b), b.sort_key()))
        # Loads in name order (clingo's string order), as canonical_visit_order requires.
        for obj in sorted(owner[t] for t in trip):
            pairs.append(ActionPair(Navigate(here, loading), Load(obj, loading)))
            here = loading
        for t in trip:
            options = [b for b in near if b.target == t]
            if not options:
                return None
            b = min(options, key=lambda b, a=here: (
                _drive(task, weights, a, b) + weights.unload.get(b, 0), b.sort_key()))
            pairs.append(ActionPair(Navigate(here, b), Unload(owner[t], b, t)))
            here = b
    return TaskPlan(tuple(pairs))


def _drive(task: TaskDescription, weights: PlanWeights, a: Location, b: Location) -> int:
    if a == task.robot_start:
        return weights.first_nav.get(b, 0)
    return weights.nav.get((a, b), 0)


def _greedy_trips(task: TaskDescription, weights: PlanWeights,
                  near: list[Location]) -> list[str]:
    """Targets in the order of a greedy tour: from the loading table, the cheapest next
    unload (drive + unload weight) until the hand is full, then back (a search heuristic: the
    objects of trip ``j`` are loaded on the ``j``-th visit, so the first model is this tour)."""
    capacity = task.capacity if task.capacity is not None else len(near) + 1
    left = {b.target for b in near}
    loading = task.loading_locations()
    here = task.robot_start
    sequence: list[str] = []
    while left:
        if loading:
            here = min(loading, key=lambda b: (_drive(task, weights, here, b), b.sort_key()))
        for _ in range(min(capacity, len(left))):
            options = [b for b in near if b.target in left and b != here]
            if not options:
                break
            here = min(options, key=lambda b, a=here: (_drive(task, weights, a, b)
                                                       + weights.unload.get(b, 0),
                                                       b.sort_key()))
            left.discard(here.target)
            sequence.append(here.target)
    return sequence
