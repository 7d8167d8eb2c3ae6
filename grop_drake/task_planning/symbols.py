"""The task planner's symbols: locations, actions and task plans (value objects).

See :mod:`grop_drake.task_planning.planner` for the plan semantics and how the plans of a
:class:`~grop_drake.task_planning.description.TaskDescription` (in
:mod:`~grop_drake.task_planning.description`) are enumerated. Symbols meet geometry in
exactly one place: :data:`GEOMETRY_FUNCTIONS`.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterator, Mapping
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
