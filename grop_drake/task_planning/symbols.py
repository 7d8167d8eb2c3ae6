"""The task planner's symbols: locations, actions, plans and task descriptions (value objects).

See :mod:`grop_drake.task_planning.planner` for the plan semantics and how the plans of a
:class:`TaskDescription` are enumerated. Symbols meet geometry in exactly one place:
:data:`GEOMETRY_FUNCTIONS`.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable, Iterator, Mapping
from types import MappingProxyType
from typing import Final, Literal, Protocol, TypeVar

import clingo

from grop_drake.errors import UserError

__all__ = [
    "GEOMETRY_FUNCTIONS",
    "IN_HAND",
    "LOADING_TABLE",
    "ActionPair",
    "GeometryBinding",
    "Load",
    "Location",
    "LocationKind",
    "Manipulation",
    "Navigate",
    "TaskDescription",
    "TaskDescriptionError",
    "TaskPlan",
    "Unload",
    "UnsatisfiableTaskError",
    "geometry_function_name",
]

LocationKind = Literal["start", "loading", "near"]

IN_HAND: Final[str] = "robot"
"""Goal / initial-location value meaning "in the robot's hand"."""

LOADING_TABLE: Final[str] = "loading_table"
"""Initial-location value meaning "on the loading table"."""

_KIND_ORDER: Final[Mapping[str, int]] = MappingProxyType({"start": 0, "loading": 1, "near": 2})
_NAME_RE: Final = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")


class TaskDescriptionError(UserError, ValueError):
    """A task description is malformed, contradictory or unsolvable."""


class UnsatisfiableTaskError(TaskDescriptionError):
    """The task has no plan within the horizon."""


# --------------------------------------------------------------------------
# Locations and the symbol-geometry table
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Location:
    """A symbolic robot location.

    Attributes:
        kind: ``"start"`` (robot start pose), ``"loading"`` (a side of the
            loading table) or ``"near"`` (a banquet-table side near a target).
        target: Target name; only for ``kind == "near"``.
        side: Table side; for ``"loading"`` and ``"near"``.
    """

    kind: LocationKind
    target: str | None = None
    side: str | None = None

    def __post_init__(self) -> None:
        if self.kind == "start":
            ok = self.target is None and self.side is None
        elif self.kind == "loading":
            ok = self.target is None and self.side is not None
        elif self.kind == "near":
            ok = self.target is not None and self.side is not None
        else:
            raise ValueError(f"unknown location kind {self.kind!r}")
        if not ok:
            raise ValueError(
                f"bad fields for location kind {self.kind!r}: target={self.target!r}, "
                f"side={self.side!r}"
            )

    @classmethod
    def start(cls) -> Location:
        """Returns the robot start location."""
        return cls("start")

    @classmethod
    def loading(cls, side: str) -> Location:
        """Returns the loading-table side ``side``."""
        return cls("loading", side=side)

    @classmethod
    def near(cls, target: str, side: str) -> Location:
        """Returns the banquet-table side ``side`` next to ``target``."""
        return cls("near", target=target, side=side)

    @classmethod
    def parse(cls, text: str) -> Location:
        """Parses the repr form, e.g. ``"start"``, ``"loading(east)"``, ``"near(t1,south)"``.

        Args:
            text: The location in its repr form.

        Returns:
            The location.

        Raises:
            ValueError: If ``text`` is not a location.
        """
        m = re.fullmatch(r"\s*(\w+)\s*(?:\(([^()]*)\))?\s*", text)
        if m is None:
            raise ValueError(f"cannot parse location {text!r}")
        kind = m.group(1)
        args = [a.strip() for a in m.group(2).split(",")] if m.group(2) is not None else []
        if kind == "start" and not args:
            return cls.start()
        if kind == "loading" and len(args) == 1:
            return cls.loading(args[0])
        if kind == "near" and len(args) == 2:
            return cls.near(args[0], args[1])
        raise ValueError(f"cannot parse location {text!r}")

    def sort_key(self) -> tuple[int, str, str]:
        """Returns a key ordering locations by kind, then target, then side."""
        return (_KIND_ORDER[self.kind], self.target or "", self.side or "")

    def to_symbol(self) -> clingo.Symbol:
        """Returns the clingo term of this location (see ``domain.lp``)."""
        if self.kind == "start":
            return clingo.Function("start")
        if self.kind == "loading":
            return clingo.Function("loading", [clingo.String(self.side)])
        return clingo.Function("near", [clingo.String(self.target), clingo.String(self.side)])

    @classmethod
    def from_symbol(cls, symbol: clingo.Symbol) -> Location:
        """Inverse of :meth:`to_symbol`."""
        args = [a.string for a in symbol.arguments]
        if symbol.name == "start":
            return cls.start()
        if symbol.name == "loading":
            return cls.loading(args[0])
        if symbol.name == "near":
            return cls.near(args[0], args[1])
        raise ValueError(f"not a location term: {symbol}")

    def __repr__(self) -> str:
        if self.kind == "start":
            return "start"
        if self.kind == "loading":
            return f"loading({self.side})"
        return f"near({self.target},{self.side})"


RegionT_co = TypeVar("RegionT_co", covariant=True)


class GeometryBinding(Protocol[RegionT_co]):
    """Signature of a geometric function of the motion layer.

    Each function named in :data:`GEOMETRY_FUNCTIONS` maps a symbolic
    location of its kind to a geometric region (e.g. a set of base poses the
    navigation goal is sampled from).
    """

    def __call__(self, location: Location, /) -> RegionT_co:
        """Returns the region of ``location``."""
        ...


GEOMETRY_FUNCTIONS: Final[Mapping[str, str]] = MappingProxyType(
    {
        "start": "start_pose",
        "loading": "loading_side_region",
        "near": "banquet_side_region",
    }
)
"""The single place where symbols meet geometry.

Maps each :attr:`Location.kind` to the *name* of the motion-layer function
(a :class:`GeometryBinding`) that turns a location of that kind into a
region.  The functions themselves live in the motion layer; look them up with
:func:`geometry_function_name`.
"""


def geometry_function_name(location: Location) -> str:
    """Returns the motion-layer function name for ``location`` (see :data:`GEOMETRY_FUNCTIONS`).

    Args:
        location: A symbolic location.

    Returns:
        The name of the :class:`GeometryBinding` to call with ``location``.
    """
    return GEOMETRY_FUNCTIONS[location.kind]


# --------------------------------------------------------------------------
# Actions and plans
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Navigate:
    """Drive from ``src`` to ``dst``; ``src == dst`` is the no-op ``stay``.

    Attributes:
        src: Location before the navigation.
        dst: Location after the navigation.
    """

    src: Location
    dst: Location

    @property
    def is_stay(self) -> bool:
        """Whether this is the no-op navigation (robot already at ``dst``)."""
        return self.src == self.dst

    def sort_key(self) -> tuple:
        """Returns a deterministic ordering key."""
        return (self.src.sort_key(), self.dst.sort_key())

    def __repr__(self) -> str:
        if self.is_stay:
            return f"stay({self.dst!r})"
        return f"nav({self.src!r}→{self.dst!r})"


@dataclasses.dataclass(frozen=True)
class Load:
    """Pick object ``obj`` from the loading table while standing at ``loc``.

    Attributes:
        obj: Object name.
        loc: A ``"loading"`` location.
    """

    obj: str
    loc: Location

    def sort_key(self) -> tuple:
        """Returns a deterministic ordering key."""
        return (0, self.obj, self.loc.sort_key())

    def __repr__(self) -> str:
        return f"load({self.obj})"


@dataclasses.dataclass(frozen=True)
class Unload:
    """Place held object ``obj`` at ``target`` while standing at ``loc``.

    Attributes:
        obj: Object name.
        loc: A ``"near"`` location next to ``target``.
        target: The object's goal target.
    """

    obj: str
    loc: Location
    target: str

    def sort_key(self) -> tuple:
        """Returns a deterministic ordering key."""
        return (1, self.obj, self.loc.sort_key())

    def __repr__(self) -> str:
        return f"unload({self.obj},{self.target})"


Manipulation = Load | Unload


@dataclasses.dataclass(frozen=True)
class ActionPair:
    """One navigation followed by one manipulation at its destination.

    Attributes:
        navigate: The navigation action (possibly ``stay``).
        manipulate: The manipulation done at ``navigate.dst``.
    """

    navigate: Navigate
    manipulate: Manipulation

    def __post_init__(self) -> None:
        if self.manipulate.loc != self.navigate.dst:
            raise ValueError(
                f"manipulation at {self.manipulate.loc!r} does not follow a navigation to "
                f"{self.navigate.dst!r}"
            )

    @property
    def location(self) -> Location:
        """Where the manipulation happens."""
        return self.navigate.dst

    def sort_key(self) -> tuple:
        """Returns a deterministic ordering key."""
        return (self.navigate.sort_key(), self.manipulate.sort_key())

    def __repr__(self) -> str:
        return f"{self.navigate!r} {self.manipulate!r}"


@dataclasses.dataclass(frozen=True)
class TaskPlan:
    """A task plan: a sequence of (navigate, manipulate) pairs.

    Attributes:
        pairs: The pairs in execution order.
    """

    pairs: tuple[ActionPair, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "pairs", tuple(self.pairs))
        for prev, nxt in zip(self.pairs, self.pairs[1:], strict=False):
            if nxt.navigate.src != prev.navigate.dst:
                raise ValueError(f"pair {nxt!r} does not start where {prev!r} ended")

    @property
    def actions(self) -> tuple[Navigate | Manipulation, ...]:
        """All actions, flattened: ``(nav_0, manip_0, nav_1, manip_1, ...)``."""
        return tuple(a for p in self.pairs for a in (p.navigate, p.manipulate))

    @property
    def load_pairs(self) -> tuple[ActionPair, ...]:
        """The pairs whose manipulation is a :class:`Load`."""
        return tuple(p for p in self.pairs if isinstance(p.manipulate, Load))

    @property
    def unload_pairs(self) -> tuple[ActionPair, ...]:
        """The pairs whose manipulation is an :class:`Unload`."""
        return tuple(p for p in self.pairs if isinstance(p.manipulate, Unload))

    @property
    def num_moves(self) -> int:
        """Number of real (non-``stay``) navigations."""
        return sum(not p.navigate.is_stay for p in self.pairs)

    def sort_key(self) -> tuple:
        """Key ordering plans by length, then real navigations, then lexicographically."""
        return (len(self.pairs), self.num_moves, tuple(p.sort_key() for p in self.pairs))

    def __len__(self) -> int:
        return len(self.pairs)

    def __iter__(self) -> Iterator[ActionPair]:
        return iter(self.pairs)

    def __repr__(self) -> str:
        return "TaskPlan[" + " ".join(repr(p) for p in self.pairs) + "]"


# --------------------------------------------------------------------------
# Task description
# --------------------------------------------------------------------------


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
