"""Symbolic task planner for GROP (Zhang et al., Section III) on top of clingo.

A mobile manipulator moves objects from a loading table to target positions
on a banquet table.  The domain is written in Answer Set Programming
(``domain.lp`` and ``pruning.lp`` next to this file) and solved with clingo's
Python API; this module turns a :class:`TaskDescription` into facts, enumerates
every satisficing plan and returns them as value objects.

Plan semantics (what GROP iterates over)
----------------------------------------
A :class:`TaskPlan` is a sequence of :class:`ActionPair` s
``<(a^n_0, a^m_0), (a^n_1, a^m_1), ...>``.  Every pair is one navigation
followed by exactly one manipulation (:class:`Load` or :class:`Unload`) at the
navigation's destination.  When the robot already stands at that location the
navigation is the no-op ``stay`` (``Navigate(src, dst)`` with ``src == dst``,
see :attr:`Navigate.is_stay`), so loading three objects at one side is
``nav(start→loading(south)) load(o1) stay load(o2) stay load(o3)`` and no
fake navigation is ever needed.  A pair's navigation must follow an edge of
the location graph (complete by default); multi-hop routes are not planned
symbolically, the motion layer drives each navigation as one query.

Which plans are enumerated
--------------------------
All plans that reach the goals, minus pointless ones:

* objects without a goal are never touched, objects are loaded at most once
  and only unloaded at their goal target (enforced by the domain);
* ``canonical_visit_order`` (default on): manipulations during one visit of a
  location (a run of ``stay`` pairs) happen in increasing object-name order;
* ``greedy_loading`` (default on): the robot leaves the loading table only with
  a full hand or when nothing left there must be moved, i.e. no return trips
  when the capacity allows carrying everything;
* during one stay at the loading table each loading side is visited once.

Because every pair holds one manipulation, every such plan has exactly
``N = #loads + #unloads`` pairs (:meth:`TaskPlanner.minimal_horizon`).  The
default horizon is therefore ``N`` itself: a larger horizon (the "slack")
cannot add plans, only grounding work; a smaller one raises
:class:`UnsatisfiableTaskError`.

Counts with the defaults: 1 object, 1 loading side, 2 banquet sides -> 2
plans; 3 objects -> ``3! * 2**3 = 48`` (load all, then every unload order and
side); ``n`` objects -> ``n! * 2**n`` (5 -> 3840 in ~0.4 s, 6 -> 46080 in
~7 s, 8 -> ~10 million), so use ``max_plans`` or the lazy
:meth:`TaskPlanner.iter_plans` beyond ~5 objects.  With
``canonical_visit_order=False`` the load orders multiply in (3 objects ->
288); ``greedy_loading=False`` adds return trips (3 objects -> 288); two
loading sides give 672 for 3 objects.  The loading demo (1 object, loading
sides south and east, goal :data:`IN_HAND`) gives 2 plans.

Plans are sorted by :meth:`TaskPlan.sort_key`: number of pairs, number of
real navigations, then lexicographically by location and object names.

Symbols meet geometry in exactly one place: :data:`GEOMETRY_FUNCTIONS`.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Final

import clingo

from grop_drake.task_planning.description import TaskDescription
from grop_drake.task_planning.symbols import (
    IN_HAND,
    LOADING_TABLE,
    ActionPair,
    Load,
    Location,
    Manipulation,
    Navigate,
    TaskPlan,
    Unload,
    UnsatisfiableTaskError,
)

__all__ = ["TaskPlanner"]

_LOGGER: Final = logging.getLogger(__name__)
_PROGRAM_DIR: Final[Path] = Path(__file__).resolve().parent
_PROGRAM_FILES: Final[tuple[str, ...]] = ("domain.lp", "pruning.lp")
#: Bound of :meth:`TaskPlanner.first_plans`' memo (tasks; cleared when full).
_MAX_MEMOISED_TASKS: Final = 256


# --------------------------------------------------------------------------
# Planner
# --------------------------------------------------------------------------


def _log_clingo(code: clingo.MessageCode, message: str) -> None:
    _LOGGER.debug("clingo %s: %s", code.name, message)


def _s(name: str) -> str:
    return str(clingo.String(name))


class TaskPlanner:
    """Enumerates all satisficing GROP task plans with clingo.

    Args:
        horizon: Maximum number of (navigate, manipulate) pairs.  ``None``
            (default) uses :meth:`minimal_horizon`, which under the module's
            plan semantics is also the length of every plan, so no slack is
            needed.
        max_plans: Stop after this many distinct plans (``None``: all).  The
            returned subset is the first ``max_plans`` in clingo's
            (deterministic, single-threaded) enumeration order, then sorted.
        canonical_visit_order: Order same-location manipulations by object
            name (see module docstring).
        greedy_loading: Leave the loading table only when full or done.
    """

    def __init__(
        self,
        horizon: int | None = None,
        max_plans: int | None = None,
        *,
        canonical_visit_order: bool = True,
        greedy_loading: bool = True,
    ) -> None:
        if horizon is not None and (isinstance(horizon, bool) or horizon < 0):
            raise ValueError(f"horizon must be a non-negative int or None, got {horizon!r}")
        if max_plans is not None and (isinstance(max_plans, bool) or max_plans < 1):
            raise ValueError(f"max_plans must be a positive int or None, got {max_plans!r}")
        self.horizon = horizon
        self.max_plans = max_plans
        self.canonical_visit_order = canonical_visit_order
        self.greedy_loading = greedy_loading
        self._first: dict[tuple[str, int], tuple[TaskPlan, ...]] = {}

    @staticmethod
    def minimal_horizon(task: TaskDescription) -> int:
        """Returns the number of pairs every plan of ``task`` has (#loads + #unloads)."""
        return len(task.objects_to_load()) + len(task.objects_to_unload())

    def facts(self, task: TaskDescription) -> str:
        """Returns the ASP facts encoding ``task`` (and this planner's options).

        Args:
            task: The task.

        Returns:
            The facts as ASP text, one per line.
        """
        lines = [f"horizon({self._horizon(task)})."]
        lines += [f"object({_s(o)})." for o in task.objects]
        lines += [f"target({_s(t)})." for t in task.targets]
        lines += [f"side({_s(s)})." for s in task.sides]
        lines += [f"loading_side({_s(s)})." for s in task.loading_sides]
        for target, blocked in task.forbidden.items():
            lines += [f"forbidden({_s(target)},{_s(s)})." for s in blocked]
        lines.append(f"robot_start({task.robot_start.to_symbol()}).")
        for obj, place in task.object_locations.items():
            if place == LOADING_TABLE:
                lines.append(f"init_table({_s(obj)}).")
            elif place == IN_HAND:
                lines.append(f"init_inhand({_s(obj)}).")
            else:
                lines.append(f"init_at({_s(obj)},{_s(place)}).")
        for obj, goal in task.goals.items():
            if goal == IN_HAND:
                lines.append(f"goal_inhand({_s(obj)}).")
            else:
                lines.append(f"goal_at({_s(obj)},{_s(goal)}).")
        if task.capacity is not None:
            lines.append(f"capacity({task.capacity}).")
        if task.connections is None:
            lines.append("complete_graph.")
        else:
            lines += [f"connected({a.to_symbol()},{b.to_symbol()})." for a, b in task.connections]
        if self.canonical_visit_order:
            lines.append("option(canonical_visit_order).")
        if self.greedy_loading:
            lines.append("option(greedy_loading).")
        return "\n".join(lines) + "\n"

    def iter_plans(self, task: TaskDescription) -> Iterator[TaskPlan]:
        """Yields distinct plans lazily, in clingo's enumeration order.

        Args:
            task: The task.

        Yields:
            Distinct task plans (at most ``max_plans``).

        Raises:
            UnsatisfiableTaskError: If the task has no plan within the horizon.
        """
        horizon = self._horizon(task)
        minimum = self.minimal_horizon(task)
        if horizon < minimum:
            raise UnsatisfiableTaskError(
                f"unsatisfiable: horizon {horizon} is below the {minimum} (navigate, manipulate) "
                "pairs the task needs"
            )
        # Every choice atom (load/unload) is shown and fixes the rest of the model,
        # so models and shown atom sets correspond 1:1: no projection needed.
        ctl = clingo.Control(["--models=0", "--parallel-mode=1"], logger=_log_clingo)
        for name in _PROGRAM_FILES:
            ctl.load(str(_PROGRAM_DIR / name))
        ctl.add("base", [], self.facts(task))
        ctl.ground([("base", [])])
        decode = _Decoder(task)
        seen: set[TaskPlan] = set()
        limit = self.max_plans if self.max_plans is not None else math.inf
        with ctl.solve(yield_=True) as handle:
            for model in handle:
                plan = decode(model.symbols(shown=True))
                if plan in seen:
                    continue
                seen.add(plan)
                yield plan
                if len(seen) >= limit:
                    break
        if not seen:
            hint = "" if task.connections is None else " (check the navigation connections)"
            raise UnsatisfiableTaskError(
                f"unsatisfiable: no task plan within horizon {horizon}{hint}"
            )

    def first_plans(self, task: TaskDescription, count: int) -> tuple[TaskPlan, ...]:
        """The first ``count`` plans of :meth:`iter_plans`, memoised per task (the facts).

        Every method of a study plans the same task; the enumeration is deterministic, so it
        runs once per planner instance and task.
        """
        key = (self.facts(task), int(count))
        hit = self._first.get(key)
        if hit is None:
            hit = tuple(itertools.islice(self.iter_plans(task), int(count)))
            if len(self._first) >= _MAX_MEMOISED_TASKS:
                self._first.clear()
            self._first[key] = hit
        return hit

    def plan(self, task: TaskDescription) -> list[TaskPlan]:
        """Returns all satisficing plans, deduplicated and sorted by :meth:`TaskPlan.sort_key`.

        Args:
            task: The task.

        Returns:
            The plans (never empty; a task whose goals already hold gives one
            empty plan).

        Raises:
            UnsatisfiableTaskError: If the task has no plan within the horizon.
        """
        return sorted(self.iter_plans(task), key=TaskPlan.sort_key)

    def _horizon(self, task: TaskDescription) -> int:
        return self.minimal_horizon(task) if self.horizon is None else self.horizon


class _Decoder:
    """Turns shown atoms into plans, caching the (slow, FFI-bound) symbol access."""

    def __init__(self, task: TaskDescription) -> None:
        self._goals = task.goals
        self._cache: dict[clingo.Symbol, tuple[int, Navigate | Manipulation]] = {}

    def _atom(self, sym: clingo.Symbol) -> tuple[int, Navigate | Manipulation]:
        hit = self._cache.get(sym)
        if hit is not None:
            return hit
        args = sym.arguments
        step = args[-1].number
        action: Navigate | Manipulation
        if sym.name == "nav":
            action = Navigate(Location.from_symbol(args[0]), Location.from_symbol(args[1]))
        elif sym.name == "load":
            action = Load(args[0].string, Location.from_symbol(args[1]))
        elif sym.name == "unload":
            obj = args[0].string
            action = Unload(obj, Location.from_symbol(args[1]), self._goals[obj])
        else:
            raise RuntimeError(f"unexpected shown atom {sym}")
        self._cache[sym] = hit = (step, action)
        return hit

    def __call__(self, symbols: Iterable[clingo.Symbol]) -> TaskPlan:
        navs: dict[int, Navigate] = {}
        manips: dict[int, Manipulation] = {}
        for sym in symbols:
            step, action = self._atom(sym)
            if isinstance(action, Navigate):
                navs[step] = action
            else:
                manips[step] = action
        steps = sorted(manips)
        if steps != sorted(navs) or steps != list(range(1, len(steps) + 1)):
            raise RuntimeError(f"malformed model: navigations {navs}, manipulations {manips}")
        return TaskPlan(tuple(ActionPair(navs[t], manips[t]) for t in steps))
