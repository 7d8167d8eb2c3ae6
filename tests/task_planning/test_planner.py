"""Tests for the clingo task planner (grop_drake.task_planning.planner).

The planner's output is checked against two independent Python references
written here: a simulator of preconditions/effects (every returned plan must be
executable and reach the goals) and a brute-force enumerator that applies the
same documented pruning rules by depth-first search (the plan *sets* must be
equal).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import pytest

from grop_drake.task_planning import (
    GEOMETRY_FUNCTIONS,
    IN_HAND,
    LOADING_TABLE,
    ActionPair,
    Load,
    Location,
    Navigate,
    TaskDescription,
    TaskDescriptionError,
    TaskPlan,
    TaskPlanner,
    Unload,
    UnsatisfiableTaskError,
    geometry_function_name,
)


def banquet_task(n: int, **kwargs: object) -> TaskDescription:
    """Returns the standard task: objects o1..on go to targets t1..tn."""
    objects = tuple(f"o{i}" for i in range(1, n + 1))
    targets = tuple(f"t{i}" for i in range(1, n + 1))
    return TaskDescription(
        objects=objects, goals=dict(zip(objects, targets, strict=True)), targets=targets, **kwargs
    )


def loading_demo() -> TaskDescription:
    """The real-robot demo: go to the south or east loading side and load the object."""
    return TaskDescription(objects=("o1",), goals={"o1": IN_HAND}, loading_sides=("south", "east"))


# --------------------------------------------------------------------------
# Independent reference: simulator and brute-force enumerator
# --------------------------------------------------------------------------


@dataclass
class _State:
    robot: Location
    on_table: set[str]
    inhand: set[str]
    at: dict[str, str] = field(default_factory=dict)


def _initial_state(task: TaskDescription) -> _State:
    places = task.object_locations
    return _State(
        robot=task.robot_start,
        on_table={o for o, p in places.items() if p == LOADING_TABLE},
        inhand={o for o, p in places.items() if p == IN_HAND},
        at={o: p for o, p in places.items() if p not in (LOADING_TABLE, IN_HAND)},
    )


def _edge_ok(task: TaskDescription, src: Location, dst: Location) -> bool:
    if task.connections is None:
        return True
    return (src, dst) in task.connections or (dst, src) in task.connections


def _goals_hold(task: TaskDescription, state: _State) -> bool:
    return all(
        (o in state.inhand) if g == IN_HAND else state.at.get(o) == g for o, g in task.goals.items()
    )


def _apply(task: TaskDescription, state: _State, pair: ActionPair) -> _State:
    """Applies one pair; raises AssertionError on a violated precondition."""
    nav, manip = pair.navigate, pair.manipulate
    assert nav.src == state.robot, f"{pair} does not start at {state.robot}"
    if nav.src != nav.dst:
        assert _edge_ok(task, nav.src, nav.dst), f"no edge for {nav}"
    assert manip.loc == nav.dst
    new = _State(nav.dst, set(state.on_table), set(state.inhand), dict(state.at))
    loc = nav.dst
    if isinstance(manip, Load):
        assert loc.kind == "loading" and loc.side in task.loading_sides
        assert manip.obj in new.on_table and manip.obj in task.goals
        new.on_table.remove(manip.obj)
        new.inhand.add(manip.obj)
    else:
        assert isinstance(manip, Unload)
        goal = task.goals[manip.obj]
        assert manip.target == goal != IN_HAND
        assert loc.kind == "near" and loc.target == goal and loc.side in task.free_sides(goal)
        assert manip.obj in new.inhand
        new.inhand.remove(manip.obj)
        new.at[manip.obj] = goal
    if task.capacity is not None:
        assert len(new.inhand) <= task.capacity
    return new


def simulate(task: TaskDescription, plan: TaskPlan) -> None:
    """Executes ``plan`` symbolically and checks that it reaches the goals."""
    state = _initial_state(task)
    for pair in plan.pairs:
        state = _apply(task, state, pair)
    assert _goals_hold(task, state), f"goals not reached by {plan}"


def _candidates(task: TaskDescription, state: _State) -> Iterator[ActionPair]:
    for obj in sorted(state.on_table):
        if obj in task.goals:
            for loc in task.loading_locations():
                yield ActionPair(Navigate(state.robot, loc), Load(obj, loc))
    for obj in sorted(state.inhand):
        goal = task.goals.get(obj, IN_HAND)
        if goal != IN_HAND:
            for side in task.free_sides(goal):
                loc = Location.near(goal, side)
                yield ActionPair(Navigate(state.robot, loc), Unload(obj, loc, goal))


def _pruned(
    task: TaskDescription,
    state: _State,
    history: tuple[ActionPair, ...],
    pair: ActionPair,
    canonical: bool,
    greedy: bool,
) -> bool:
    nav, manip = pair.navigate, pair.manipulate
    stay_after_manip = nav.src == nav.dst and history and history[-1].location == nav.dst
    if canonical and stay_after_manip and manip.obj < history[-1].manipulate.obj:
        return True
    if nav.src != nav.dst and nav.src.kind == "loading" and nav.dst.kind != "loading" and greedy:
        remaining = any(o in task.goals for o in state.on_table)
        full = task.capacity is not None and len(state.inhand) >= task.capacity
        if remaining and not full:
            return True
    if nav.src != nav.dst and nav.dst.kind == "loading":
        for earlier in reversed(history):
            if earlier.location.kind != "loading":
                break
            if earlier.location == nav.dst:
                return True
    return False


def brute_force(
    task: TaskDescription, horizon: int, canonical: bool = True, greedy: bool = True
) -> set[TaskPlan]:
    """All plans of at most ``horizon`` pairs under the documented pruning rules."""
    found: set[TaskPlan] = set()

    def dfs(state: _State, history: tuple[ActionPair, ...]) -> None:
        if _goals_hold(task, state):
            found.add(TaskPlan(history))
        if len(history) == horizon:
            return
        for pair in _candidates(task, state):
            if pair.navigate.src != pair.navigate.dst and not _edge_ok(
                task, pair.navigate.src, pair.navigate.dst
            ):
                continue
            if _pruned(task, state, history, pair, canonical, greedy):
                continue
            try:
                nxt = _apply(task, state, pair)
            except AssertionError:
                continue
            dfs(nxt, (*history, pair))

    dfs(_initial_state(task), ())
    return found


# --------------------------------------------------------------------------
# Value objects
# --------------------------------------------------------------------------


def test_location_reprs_and_parse() -> None:
    locs = [Location.start(), Location.loading("east"), Location.near("t1", "south")]
    assert [repr(x) for x in locs] == ["start", "loading(east)", "near(t1,south)"]
    assert Location(kind="near", target="t1", side="south") == locs[2]
    for loc in locs:
        assert Location.parse(repr(loc)) == loc
        assert Location.from_symbol(loc.to_symbol()) == loc
    with pytest.raises(ValueError):
        Location("near", side="south")
    with pytest.raises(ValueError):
        Location.parse("near(t1)")


def test_action_and_plan_reprs() -> None:
    s, ls = Location.start(), Location.loading("south")
    near = Location.near("t1", "north")
    plan = TaskPlan(
        (
            ActionPair(Navigate(s, ls), Load("o1", ls)),
            ActionPair(Navigate(ls, near), Unload("o1", near, "t1")),
        )
    )
    assert repr(plan) == (
        "TaskPlan[nav(start→loading(south)) load(o1) "
        "nav(loading(south)→near(t1,north)) unload(o1,t1)]"
    )
    assert repr(Navigate(ls, ls)) == "stay(loading(south))"
    assert len(plan) == 2
    assert plan.actions[0] == Navigate(s, ls) and plan.actions[3] == Unload("o1", near, "t1")
    assert [p.manipulate.obj for p in plan.unload_pairs] == ["o1"]
    with pytest.raises(ValueError):
        ActionPair(Navigate(s, ls), Unload("o1", near, "t1"))
    with pytest.raises(ValueError):
        TaskPlan((plan.pairs[1], plan.pairs[0]))


def test_geometry_table_covers_every_location_kind() -> None:
    assert set(GEOMETRY_FUNCTIONS) == {"start", "loading", "near"}
    assert geometry_function_name(Location.near("t1", "south")) == "banquet_side_region"
    assert geometry_function_name(Location.loading("east")) == "loading_side_region"
    assert geometry_function_name(Location.start()) == "start_pose"
    with pytest.raises(TypeError):
        GEOMETRY_FUNCTIONS["near"] = "other"  # type: ignore[index]


# --------------------------------------------------------------------------
# Plan enumeration
# --------------------------------------------------------------------------


def test_three_objects_give_48_valid_distinct_plans() -> None:
    task = banquet_task(3)
    plans = TaskPlanner().plan(task)
    assert len(plans) == 48 == math.factorial(3) * 2**3
    assert len(set(plans)) == 48
    for plan in plans:
        simulate(task, plan)
        assert len(plan) == 6 and len(plan.actions) == 12
        assert len(plan.unload_pairs) == 3 and plan.num_moves == 4
        kinds = [type(a) for a in plan.actions]
        assert kinds[0::2] == [Navigate] * 6
        assert all(k in (Load, Unload) for k in kinds[1::2])
    # All loads first (one visit, canonical order), then every order x side choice.
    assert {tuple(repr(p) for p in plan.load_pairs) for plan in plans} == {
        (
            "nav(start→loading(south)) load(o1)",
            "stay(loading(south)) load(o2)",
            "stay(loading(south)) load(o3)",
        )
    }
    choices = {tuple(p.location for p in plan.unload_pairs) for plan in plans}
    assert len(choices) == 48
    assert repr(plans[0]).startswith("TaskPlan[nav(start→loading(south)) load(o1) stay(")


def test_order_is_deterministic_and_sorted() -> None:
    task = banquet_task(3)
    first, second = TaskPlanner().plan(task), TaskPlanner().plan(task)
    assert first == second
    assert first == sorted(first, key=TaskPlan.sort_key)


def test_one_object_gives_south_and_north() -> None:
    plans = TaskPlanner().plan(banquet_task(1))
    assert [p.unload_pairs[0].location.side for p in plans] == ["north", "south"]


def test_loading_demo_gives_two_plans() -> None:
    task = loading_demo()
    plans = TaskPlanner().plan(task)
    assert [repr(p) for p in plans] == [
        "TaskPlan[nav(start→loading(east)) load(o1)]",
        "TaskPlan[nav(start→loading(south)) load(o1)]",
    ]
    for plan in plans:
        simulate(task, plan)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_count_grows_as_factorial_times_sides(n: int) -> None:
    assert len(TaskPlanner().plan(banquet_task(n))) == math.factorial(n) * 2**n


@pytest.mark.parametrize(
    ("task", "options", "expected"),
    [
        (banquet_task(3), {}, 48),
        (banquet_task(3), {"canonical_visit_order": False}, 288),
        (banquet_task(3), {"greedy_loading": False}, None),
        (banquet_task(3, capacity=1), {}, 48),
        (banquet_task(3, capacity=2), {}, None),
        (banquet_task(3, loading_sides=("south", "east")), {}, None),
        (banquet_task(3, forbidden={"t2": ("south",)}), {}, 24),
        (banquet_task(2, object_locations={"o1": IN_HAND}), {}, None),
        (banquet_task(2, robot_start="loading(south)"), {}, 8),
        (
            TaskDescription(
                objects=("a", "b", "c"),
                goals={"a": "t1", "b": IN_HAND},
                targets=("t1", "t2"),
                loading_sides=("south", "east"),
                capacity=2,
            ),
            {},
            None,
        ),
    ],
)
def test_matches_brute_force(task: TaskDescription, options: Mapping, expected: int | None) -> None:
    planner = TaskPlanner(**options)
    plans = planner.plan(task)
    reference = brute_force(
        task,
        TaskPlanner.minimal_horizon(task),
        canonical=options.get("canonical_visit_order", True),
        greedy=options.get("greedy_loading", True),
    )
    assert len(plans) == len(set(plans))
    assert set(plans) == reference
    for plan in plans:
        simulate(task, plan)
    if expected is not None:
        assert len(plans) == expected


def test_larger_horizon_adds_nothing() -> None:
    task = banquet_task(2, capacity=1)
    assert TaskPlanner(horizon=7).plan(task) == TaskPlanner().plan(task)


def test_navigation_graph_restricts_plans() -> None:
    s, ls = Location.start(), Location.loading("south")
    n1, s1 = Location.near("t1", "north"), Location.near("t1", "south")
    task = banquet_task(1, connections=((s, ls), (ls, n1), (s, s1)))
    plans = TaskPlanner().plan(task)
    assert [p.unload_pairs[0].location for p in plans] == [n1]
    simulate(task, plans[0])


def test_max_plans_and_lazy_iteration() -> None:
    task = banquet_task(5)
    few = TaskPlanner(max_plans=10).plan(task)
    assert len(few) == 10 and few == sorted(few, key=TaskPlan.sort_key)
    for plan in few:
        simulate(task, plan)
    stream = TaskPlanner().iter_plans(banquet_task(8))
    first = next(stream)
    stream.close()
    assert len(first) == 16


def test_goals_already_satisfied_give_the_empty_plan() -> None:
    task = TaskDescription(
        objects=("o1",), goals={"o1": "t1"}, targets=("t1",), object_locations={"o1": "t1"}
    )
    assert TaskPlanner().plan(task) == [TaskPlan(())]


def test_facts_mention_options_and_capacity() -> None:
    facts = TaskPlanner(greedy_loading=False).facts(banquet_task(1, capacity=1))
    assert 'goal_at("o1","t1").' in facts and "capacity(1)." in facts
    assert "option(canonical_visit_order)." in facts
    assert "option(greedy_loading)." not in facts


def test_task_description_is_frozen_and_copies_inputs() -> None:
    goals = {"o1": "t1"}
    task = TaskDescription(objects=("o1",), goals=goals, targets=("t1",))
    goals["o1"] = "t2"
    assert task.goals["o1"] == "t1"
    assert task.robot_start == Location.start()
    assert hash(task) == hash(TaskDescription(objects=("o1",), goals={"o1": "t1"}, targets=("t1",)))
    with pytest.raises(AttributeError):
        task.capacity = 2  # type: ignore[misc]


# --------------------------------------------------------------------------
# Bad task descriptions
# --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"goals": {"o9": "t1"}}, "unknown object 'o9' in goals"),
        ({"goals": {"o1": "t9"}}, "goal target 't9'"),
        ({"objects": ("o1", "o1")}, "duplicate name 'o1' in objects"),
        ({"targets": ("t1", "t1")}, "duplicate name 't1' in targets"),
        ({"sides": ("south", "south")}, "duplicate name 'south' in sides"),
        ({"forbidden": {"t1": ("south", "north")}}, "unreachable goal"),
        ({"object_locations": [("o1", LOADING_TABLE), ("o1", IN_HAND)]}, "contradictory facts"),
        ({"capacity": 0}, "capacity must be at least 1"),
        ({"capacity": True}, "capacity must be a positive int"),
        ({"goals": {"o1": "t1", "o2": "t1"}, "objects": ("o1", "o2")}, "goal of both"),
        ({"objects": ("o1", "o2"), "object_locations": {"o2": "t1"}}, "occupied"),
        ({"object_locations": {"o1": "shelf"}}, "unknown place 'shelf'"),
        ({"object_locations": {"o9": IN_HAND}}, "unknown object 'o9' in object_locations"),
        ({"targets": ("t1", "robot")}, "reserved"),
        ({"objects": ("bad name",)}, "bad name"),
        ({"forbidden": {"t9": ("south",)}}, "unknown target 't9' in forbidden"),
        ({"forbidden": {"t1": ("west",)}}, "unknown side 'west'"),
        ({"loading_sides": ()}, "loading_sides is empty"),
        ({"robot_start": "kitchen"}, "bad robot_start"),
        ({"robot_start": Location.loading("west")}, "unknown loading side"),
        (
            {"connections": ((Location.start(), Location.near("t1", "south")),)},
            "no loading side is connected",
        ),
    ],
)
def test_bad_task_descriptions(kwargs: dict, message: str) -> None:
    base: dict = {"objects": ("o1",), "goals": {"o1": "t1"}, "targets": ("t1",)}
    base.update(kwargs)
    with pytest.raises(TaskDescriptionError, match=message):
        TaskDescription(**base)


def test_unsatisfiable_within_horizon() -> None:
    with pytest.raises(UnsatisfiableTaskError, match="unsatisfiable: horizon 2"):
        TaskPlanner(horizon=2).plan(banquet_task(3))


def test_unsatisfiable_capacity_raises_instead_of_empty_list() -> None:
    task = TaskDescription(objects=("a", "b"), goals={"a": IN_HAND, "b": IN_HAND}, capacity=1)
    with pytest.raises(UnsatisfiableTaskError, match="no task plan"):
        TaskPlanner().plan(task)
    assert issubclass(UnsatisfiableTaskError, TaskDescriptionError)
    assert issubclass(TaskDescriptionError, ValueError)


def test_unsatisfiable_navigation_graph_mentions_connections() -> None:
    # Both sides are reachable from start, but there is no direct edge from the
    # loading side to a banquet side, and passing through start is no pair.
    s, ls = Location.start(), Location.loading("south")
    task = banquet_task(1, connections=((s, ls), (s, Location.near("t1", "south"))))
    with pytest.raises(UnsatisfiableTaskError, match="connections"):
        TaskPlanner().plan(task)


def test_bad_planner_arguments() -> None:
    with pytest.raises(ValueError):
        TaskPlanner(horizon=-1)
    with pytest.raises(ValueError):
        TaskPlanner(max_plans=0)


def test_first_plans_is_the_memoised_head_of_the_enumeration() -> None:
    planner = TaskPlanner()
    task = TaskDescription.for_targets(("t1", "t2"))
    head = planner.first_plans(task, 3)
    assert head == tuple(list(planner.iter_plans(task))[:3])
    assert planner.first_plans(task, 3) is head  # memoised
    assert len(planner.first_plans(task, 1000)) == len(planner.plan(task))
    other = TaskDescription.for_targets(("t1", "t3"))
    assert planner.first_plans(other, 3) != head  # keyed by the task's facts
