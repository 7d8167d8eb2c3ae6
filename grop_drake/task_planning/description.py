"""The task description: what a GROP task asks for (objects, goals, targets, sides, where
things start, capacity, forbidden sides, connections), validated on construction.

The symbols it is written in (:class:`~grop_drake.task_planning.symbols.Location`,
:data:`~grop_drake.task_planning.symbols.IN_HAND`, ...) are in
:mod:`~grop_drake.task_planning.symbols`; :class:`~grop_drake.task_planning.planner.TaskPlanner`
enumerates its plans.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Mapping
from types import MappingProxyType
from typing import Final

from grop_drake.task_planning.symbols import (
    IN_HAND,
    LOADING_TABLE,
    Location,
    TaskDescriptionError,
)

__all__ = ["TaskDescription"]

_NAME_RE: Final = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


def _freeze_mapping(value: object, what: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise TaskDescriptionError(f"{what} must be a mapping, got {type(value).__name__}")
    return MappingProxyType(dict(value))


@dataclasses.dataclass(frozen=True)
class TaskDescription:
    """A symbolic GROP task, validated on construction.

    Attributes:
        objects: All object names in the scene.
        goals: Object -> goal; a target name (object must end there) or
            :data:`IN_HAND` (object must end in the robot's hand, as in the
            loading demo).  Objects without a goal are left alone.
        targets: Target position names on the banquet table.
        sides: Banquet-table sides; every target has one location per side.
        loading_sides: Sides of the loading table the robot can load from.
        object_locations: Initial place of each object: :data:`LOADING_TABLE`
            (default for unlisted objects), :data:`IN_HAND` or a target name.
            Either a mapping or an iterable of ``(object, place)`` facts; two
            different places for one object are rejected.
        robot_start: Initial robot location: ``"start"`` or a
            :class:`Location` (or its repr string, e.g. ``"loading(south)"``),
            useful when replanning mid-task.
        capacity: How many objects the robot can hold; ``None`` = unlimited.
        forbidden: Target -> banquet sides known to be blocked near it.
        connections: Undirected navigation edges between locations; ``None``
            means every two distinct locations are connected.
    """

    objects: tuple[str, ...]
    goals: Mapping[str, str] = dataclasses.field(hash=False)
    targets: tuple[str, ...] = ()
    sides: tuple[str, ...] = ("south", "north")
    loading_sides: tuple[str, ...] = ("south",)
    object_locations: Mapping[str, str] | Iterable[tuple[str, str]] = dataclasses.field(
        default_factory=dict, hash=False
    )
    robot_start: str | Location = "start"
    capacity: int | None = None
    forbidden: Mapping[str, tuple[str, ...]] = dataclasses.field(default_factory=dict, hash=False)
    connections: tuple[tuple[Location, Location], ...] | None = None

    @classmethod
    def for_targets(cls, target_names: Iterable[str],
                    capacity: int | None = None) -> TaskDescription:
        """The paper's task: objects ``o1..on`` on the loading table, ``oi`` to the i-th
        target; the robot carries at most ``capacity`` at a time (None: all of them)."""
        names = tuple(target_names)
        objects = tuple(f"o{i + 1}" for i in range(len(names)))
        return cls(objects=objects, goals=dict(zip(objects, names, strict=True)),
                   targets=names, capacity=capacity)

    def __post_init__(self) -> None:
        setattr_ = object.__setattr__
        for name in ("objects", "targets", "sides", "loading_sides"):
            value = getattr(self, name)
            if isinstance(value, str) or not isinstance(value, Iterable):
                raise TaskDescriptionError(f"{name} must be a tuple of names, got {value!r}")
            value = tuple(value)
            setattr_(self, name, value)
            _check_names(value, name)
        for name in self.targets:
            if name in (IN_HAND, LOADING_TABLE):
                raise TaskDescriptionError(f"target name {name!r} is reserved")
        if not self.sides:
            raise TaskDescriptionError("sides must not be empty")

        goals = _freeze_mapping(self.goals, "goals")
        setattr_(self, "goals", goals)
        setattr_(self, "object_locations", self._initial_places())
        forbidden = _freeze_mapping(self.forbidden, "forbidden")
        forbidden = MappingProxyType(
            {t: _as_names(s, "forbidden sides") for t, s in forbidden.items()}
        )
        setattr_(self, "forbidden", forbidden)
        setattr_(self, "robot_start", self._start_location())
        if self.connections is not None:
            setattr_(self, "connections", tuple((a, b) for a, b in self.connections))
        self._validate()

    # -- normalisation helpers ----------------------------------------------

    def _initial_places(self) -> Mapping[str, str]:
        raw = self.object_locations
        facts = raw.items() if isinstance(raw, Mapping) else raw
        places: dict[str, str] = {}
        for fact in facts:
            try:
                obj, place = fact
            except (TypeError, ValueError):
                raise TaskDescriptionError(
                    f"object_locations fact {fact!r} is not an (object, place) pair"
                ) from None
            if obj not in self.objects:
                raise TaskDescriptionError(f"unknown object {obj!r} in object_locations")
            if obj in places and places[obj] != place:
                raise TaskDescriptionError(
                    f"contradictory facts: object {obj!r} is initially both at "
                    f"{places[obj]!r} and at {place!r}"
                )
            places[obj] = place
        for obj in self.objects:
            places.setdefault(obj, LOADING_TABLE)
        return MappingProxyType(places)

    def _start_location(self) -> Location:
        start = self.robot_start
        if isinstance(start, Location):
            return start
        if isinstance(start, str):
            try:
                return Location.parse(start)
            except ValueError as err:
                raise TaskDescriptionError(f"bad robot_start {start!r}: {err}") from None
        raise TaskDescriptionError(f"bad robot_start {start!r}")

    # -- validation -----------------------------------------------------------

    def _validate(self) -> None:
        targets = set(self.targets)
        used_targets: dict[str, str] = {}
        for obj, goal in self.goals.items():
            if obj not in self.objects:
                raise TaskDescriptionError(f"unknown object {obj!r} in goals")
            if goal != IN_HAND and goal not in targets:
                raise TaskDescriptionError(
                    f"goal target {goal!r} of object {obj!r} is not in targets {self.targets}"
                )
            if goal != IN_HAND:
                if goal in used_targets:
                    raise TaskDescriptionError(
                        f"target {goal!r} is the goal of both {used_targets[goal]!r} and {obj!r}"
                    )
                used_targets[goal] = obj

        occupied: dict[str, str] = {}
        for obj, place in self.object_locations.items():
            if place in (LOADING_TABLE, IN_HAND):
                continue
            if place not in targets:
                raise TaskDescriptionError(
                    f"object {obj!r} is initially at unknown place {place!r} (expected "
                    f"{LOADING_TABLE!r}, {IN_HAND!r} or a target)"
                )
            if place in occupied:
                raise TaskDescriptionError(
                    f"contradictory facts: objects {occupied[place]!r} and {obj!r} are both "
                    f"initially at target {place!r}"
                )
            occupied[place] = obj
            goal = self.goals.get(obj)
            if goal is not None and goal != place:
                raise TaskDescriptionError(
                    f"object {obj!r} starts at target {place!r} but must reach {goal!r}; "
                    "picking from the banquet table is not modelled"
                )
        for place, obj in occupied.items():
            other = used_targets.get(place)
            if other is not None and other != obj:
                raise TaskDescriptionError(
                    f"goal target {place!r} of {other!r} is occupied by {obj!r}"
                )

        for target, blocked in self.forbidden.items():
            if target not in targets:
                raise TaskDescriptionError(f"unknown target {target!r} in forbidden")
            for side in blocked:
                if side not in self.sides:
                    raise TaskDescriptionError(
                        f"unknown side {side!r} forbidden for target {target!r}"
                    )

        if self.capacity is not None and (
            isinstance(self.capacity, bool) or not isinstance(self.capacity, int)
        ):
            raise TaskDescriptionError(
                f"capacity must be a positive int or None, got {self.capacity!r}"
            )
        if self.capacity is not None and self.capacity < 1:
            raise TaskDescriptionError(f"capacity must be at least 1, got {self.capacity}")
        held = sum(p == IN_HAND for p in self.object_locations.values())
        if self.capacity is not None and held > self.capacity:
            raise TaskDescriptionError(
                f"contradictory facts: {held} objects initially in hand exceed capacity "
                f"{self.capacity}"
            )

        self._validate_location(self.robot_start, "robot_start")
        if self.connections is not None:
            for edge in self.connections:
                for loc in edge:
                    if not isinstance(loc, Location):
                        raise TaskDescriptionError(f"connection {edge!r} must join Locations")
                    self._validate_location(loc, "connections")

        for obj in self.objects_to_unload():
            target = self.goals[obj]
            if not self.free_sides(target):
                raise TaskDescriptionError(
                    f"unreachable goal: every side of target {target!r} (goal of {obj!r}) is "
                    "forbidden"
                )
        if self.objects_to_load() and not self.loading_sides:
            raise TaskDescriptionError(
                "unreachable goal: objects must be loaded but loading_sides is empty"
            )
        if self.connections is not None:
            self._validate_reachability()

    def _validate_location(self, loc: Location, what: str) -> None:
        if loc.kind == "loading" and loc.side not in self.loading_sides:
            raise TaskDescriptionError(f"{what}: unknown loading side in {loc!r}")
        if loc.kind == "near" and (loc.target not in self.targets or loc.side not in self.sides):
            raise TaskDescriptionError(f"{what}: unknown target or side in {loc!r}")

    def _validate_reachability(self) -> None:
        adjacency: dict[Location, set[Location]] = {}
        for a, b in self.connections or ():
            adjacency.setdefault(a, set()).add(b)
            adjacency.setdefault(b, set()).add(a)
        reached = {self.robot_start}
        frontier = [self.robot_start]
        while frontier:
            for nxt in adjacency.get(frontier.pop(), ()):
                if nxt not in reached:
                    reached.add(nxt)
                    frontier.append(nxt)
        if self.objects_to_load() and not reached & set(self.loading_locations()):
            raise TaskDescriptionError(
                "unreachable goal: no loading side is connected to the robot start"
            )
        for obj in self.objects_to_unload():
            target = self.goals[obj]
            if not reached & {Location.near(target, s) for s in self.free_sides(target)}:
                raise TaskDescriptionError(
                    f"unreachable goal: no free side of target {target!r} (goal of {obj!r}) "
                    "is connected to the robot start"
                )

    # -- queries ----------------------------------------------------------------

    def free_sides(self, target: str) -> tuple[str, ...]:
        """Returns the banquet sides of ``target`` that are not forbidden."""
        blocked = self.forbidden.get(target, ())
        return tuple(s for s in self.sides if s not in blocked)

    def loading_locations(self) -> tuple[Location, ...]:
        """Returns one location per loading side."""
        return tuple(Location.loading(s) for s in self.loading_sides)

    def objects_to_load(self) -> tuple[str, ...]:
        """Objects on the loading table whose goal is not yet satisfied."""
        return tuple(
            o for o in self.objects if o in self.goals and self.object_locations[o] == LOADING_TABLE
        )

    def objects_to_unload(self) -> tuple[str, ...]:
        """Objects that must still be placed at their goal target."""
        return tuple(
            o
            for o in self.objects
            if self.goals.get(o, IN_HAND) != IN_HAND and self.object_locations[o] != self.goals[o]
        )


def _as_names(value: object, what: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Iterable):
        raise TaskDescriptionError(f"{what} must be a tuple of names, got {value!r}")
    return tuple(value)


def _check_names(names: tuple[str, ...], what: str) -> None:
    seen: set[str] = set()
    for name in names:
        if not isinstance(name, str) or not _NAME_RE.match(name):
            raise TaskDescriptionError(f"bad name {name!r} in {what}")
        if name in seen:
            raise TaskDescriptionError(f"duplicate name {name!r} in {what}")
        seen.add(name)
