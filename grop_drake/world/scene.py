"""Seeded environment generator: chairs (and seated people in their postures) around the
banquet table, clutter on it (glasses, centrepieces; ``scenario.tabletop``) and on the floor
(bags, serving carts; ``scenario.floor_clutter``).

An *environment* is the scenario's static world plus a random chair configuration. It is plain
data (picklable, hashable), so it crosses process boundaries and keys caches; the Drake models
are added from it by :func:`grop_drake.world.tables.AddWorld`. Same ``(scenario, seed)`` gives the
same environment, always. Chairs and targets are generated relative to the scenario's actual
banquet table (:func:`~grop_drake.world.table_geometry` reads it from the plant), so moving the
table in the scenario moves everything with it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.schema import Transform
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective

from grop_drake.world.scenario import POSTURES, Scenario
from grop_drake.world.tables import TableGeometry, table_geometry

CHAIR_URI = "package://grop_drake/chair.sdf"
PERSON_URI = "package://grop_drake/person.sdf"
#: The person model of each posture (welded at the chair frame; ``person_link``).
POSTURE_URIS = {p: PERSON_URI if p == "upright" else f"package://grop_drake/person_{p}.sdf"
                for p in POSTURES}
#: Floor clutter models by kind (frame at the bottom centre, welded on the floor).
FLOOR_URIS = {"bag": "package://grop_drake/floor_bag.sdf",
              "cart": "package://grop_drake/serving_cart.sdf"}
#: Half extents (along the item's +x, along its +y) of the floor clutter, as in their SDFs.
FLOOR_HALF_EXTENTS = {"bag": (0.07, 0.16), "cart": (0.30, 0.225)}
#: Table clutter models by kind (frame at the bottom centre, welded on the table top).
CLUTTER_URIS = {"glass": "package://grop_drake/table_glass.sdf",
                "centrepiece": "package://grop_drake/centrepiece.sdf"}
#: Footprint radii of the clutter models (m), as in their SDFs.
CLUTTER_RADII = {"glass": 0.04, "centrepiece": 0.10}
CHAIR_HALF_DEPTH = 0.225


def _check_known(what: str, value: str, known: list[str]) -> None:
    """Refuses a model name the scene cannot build, naming the ones it can."""
    if value not in known:
        raise ValueError(f"unknown {what} {value!r} (known: {', '.join(known)})")


@dataclass(frozen=True)
class ChairPose:
    """A chair on the floor: seat centre (x, y), yaw (facing direction), whether occupied, and
    the posture of its person (a key of :data:`POSTURE_URIS`)."""

    x: float
    y: float
    yaw: float
    occupied: bool = False
    posture: str = "upright"

    def __post_init__(self):
        _check_known("posture", self.posture, list(POSTURE_URIS))

    def __repr__(self) -> str:
        who = ""
        if self.occupied:
            who = "+person" if self.posture == "upright" else f"+person:{self.posture}"
        return f"Chair({self.x:.2f},{self.y:.2f},{math.degrees(self.yaw):.0f}deg{who})"

    def to_list(self) -> list:
        # An upright person (or none) keeps the 4-field form, so the JSON (a cache key) of
        # every environment without postures is what it was before postures existed.
        out = [self.x, self.y, self.yaw, bool(self.occupied)]
        return out if self.posture == "upright" else [*out, self.posture]

    @staticmethod
    def from_list(v) -> ChairPose:
        return ChairPose(float(v[0]), float(v[1]), float(v[2]), bool(v[3]),
                         str(v[4]) if len(v) > 4 else "upright")


@dataclass(frozen=True)
class FloorItem:
    """A clutter object on the floor: its kind (a key of :data:`FLOOR_URIS`), the (x, y) of
    its bottom centre and its yaw."""

    kind: str
    x: float
    y: float
    yaw: float

    def __post_init__(self):
        _check_known("floor item kind", self.kind, sorted(FLOOR_URIS))


@dataclass(frozen=True)
class TabletopItem:
    """A clutter object standing on the banquet table: its kind (a key of
    :data:`CLUTTER_URIS`) and the (x, y) of its bottom centre."""

    kind: str
    x: float
    y: float

    def __post_init__(self):
        _check_known("tabletop item kind", self.kind, sorted(CLUTTER_URIS))


@dataclass(frozen=True)
class Environment:
    """One random obstacle configuration (the paper's "environment")."""

    seed: int
    chairs: tuple[ChairPose, ...]
    table: TableGeometry
    #: Clutter on the table top (empty unless the scenario's ``tabletop`` asks for it).
    tabletop: tuple[TabletopItem, ...] = ()
    #: Clutter on the floor (empty unless the scenario's ``floor_clutter`` asks for it).
    floor: tuple[FloorItem, ...] = ()

    def __repr__(self) -> str:
        people = sum(c.occupied for c in self.chairs)
        extra = f", tabletop={len(self.tabletop)}" if self.tabletop else ""
        extra += f", floor={len(self.floor)}" if self.floor else ""
        return (f"Environment(seed={self.seed}, chairs={len(self.chairs)}, people={people}"
                f"{extra})")

    def directives(self) -> list[ModelDirective]:
        """Model directives that add this environment's chairs and people (welded)."""
        out = []
        for i, chair in enumerate(self.chairs):
            X_WC = Transform()
            X_WC.translation = [chair.x, chair.y, 0.0]
            X_WC.set_rotation_rpy_deg([0.0, 0.0, math.degrees(chair.yaw)])
            out.append(ModelDirective(add_model=AddModel(name=f"chair_{i}", file=CHAIR_URI)))
            out.append(ModelDirective(add_weld=AddWeld(
                parent="world", child=f"chair_{i}::chair_link", X_PC=X_WC)))
            if chair.occupied:
                out.append(ModelDirective(add_model=AddModel(
                    name=f"person_{i}", file=POSTURE_URIS[chair.posture])))
                out.append(ModelDirective(add_weld=AddWeld(
                    parent=f"chair_{i}::chair_link", child=f"person_{i}::person_link")))
        for i, item in enumerate(self.tabletop):
            X_WI = Transform()
            X_WI.translation = [item.x, item.y, self.table.top_z]
            name = f"{item.kind}_{i}"
            out.append(ModelDirective(add_model=AddModel(name=name,
                                                         file=CLUTTER_URIS[item.kind])))
            out.append(ModelDirective(add_weld=AddWeld(
                parent="world", child=f"{name}::{_link(CLUTTER_URIS[item.kind])}", X_PC=X_WI)))
        for i, item in enumerate(self.floor):
            X_WF = Transform()
            X_WF.translation = [item.x, item.y, 0.0]
            X_WF.set_rotation_rpy_deg([0.0, 0.0, math.degrees(item.yaw)])
            name = f"floor_{item.kind}_{i}"
            out.append(ModelDirective(add_model=AddModel(name=name, file=FLOOR_URIS[item.kind])))
            out.append(ModelDirective(add_weld=AddWeld(
                parent="world", child=f"{name}::{_link(FLOOR_URIS[item.kind])}", X_PC=X_WF)))
        return out

    def to_json(self) -> str:
        """Canonical JSON of :meth:`to_dict` (sorted keys): a cache key and shard field."""
        return json.dumps(self.to_dict(), sort_keys=True)

    def to_dict(self) -> dict:
        """Plain-JSON description (stored in dataset shards)."""
        out = {"seed": self.seed, "table": self.table.to_dict(),
               "chairs": [c.to_list() for c in self.chairs]}
        # Only cluttered environments carry the keys, so the JSON (a cache key) of every
        # environment without clutter is what it was before clutter existed.
        if self.tabletop:
            out["tabletop"] = [[t.kind, t.x, t.y] for t in self.tabletop]
        if self.floor:
            out["floor"] = [[f.kind, f.x, f.y, f.yaw] for f in self.floor]
        return out

    @staticmethod
    def from_dict(d: dict) -> Environment:
        return Environment(
            seed=int(d["seed"]),
            chairs=tuple(ChairPose.from_list(c) for c in d["chairs"]),
            table=TableGeometry.from_dict(d["table"]),
            tabletop=tuple(TabletopItem(str(k), float(x), float(y))
                           for k, x, y in d.get("tabletop", ())),
            floor=tuple(FloorItem(str(k), float(x), float(y), float(w))
                        for k, x, y, w in d.get("floor", ())))


def _link(uri: str) -> str:
    # The clutter SDFs name their one link after the model file ("table_glass_link", ...).
    return uri.rsplit("/", 1)[1].removesuffix(".sdf") + "_link"


def _side_slot_xs(table: TableGeometry, pitch: float) -> np.ndarray:
    """World x of the seat slots along each long side (centred on the table)."""
    n = max(1, int(math.floor(table.size[0] / pitch)))
    return table.center[0] + (np.arange(n) - (n - 1) / 2) * pitch


def _seat_slots(table: TableGeometry, pitch: float, end_chairs: bool):
    """Nominal (x, y, outward normal angle) of every seat slot around the table."""
    cx, cy = table.center
    hx, hy = table.half
    xs = _side_slot_xs(table, pitch)
    slots = [(x, cy - hy, -math.pi / 2) for x in xs] + [(x, cy + hy, math.pi / 2) for x in xs]
    if end_chairs:
        slots += [(cx - hx, cy, math.pi), (cx + hx, cy, 0.0)]
    return slots


def seat_slot_count(scenario: Scenario) -> int:
    """How many chairs the scenario's banquet table seats (its seat slots): the most chairs an
    environment can have (:func:`make_environment` draws at most this many)."""
    params = scenario.environment
    return len(_seat_slots(table_geometry(scenario), params.seat_pitch, params.end_chairs))


def make_environment(scenario: Scenario, seed: int) -> Environment:
    """Draws a chair configuration around the scenario's banquet table.

    Args:
        scenario: Supplies the table (read from its directives) and ``scenario.environment``
            (counts, gaps, jitter, people).
        seed: Environment seed; the only source of randomness.

    Raises:
        ScenarioError: the scenario's banquet table cannot be found or is not a box table.
    """
    table = table_geometry(scenario)
    params = scenario.environment
    rng = np.random.default_rng(np.random.SeedSequence([0x5CE7E, int(seed)]))
    slots = _seat_slots(table, params.seat_pitch, params.end_chairs)
    count = int(rng.integers(params.min_chairs, min(params.max_chairs, len(slots)) + 1))
    chosen = np.sort(rng.choice(len(slots), size=count, replace=False))
    lo, hi = params.edge_gap_range
    chairs = []
    postures = _posture_draw(params.posture_weights, int(seed))
    for k in chosen:
        sx, sy, normal = slots[k]
        gap = rng.uniform(lo, hi)
        along = rng.uniform(-params.along_jitter, params.along_jitter)
        nx, ny = math.cos(normal), math.sin(normal)
        # Seat centre: out along the side normal by the gap, jittered along the edge.
        x = sx + nx * gap - ny * along
        y = sy + ny * gap + nx * along
        # A chair faces the table (opposite its slot's outward normal), with some yaw jitter.
        yaw = normal + math.pi + rng.uniform(-params.yaw_jitter, params.yaw_jitter)
        occupied = bool(rng.random() < params.people_probability)
        posture = postures() if occupied else "upright"
        chairs.append(ChairPose(float(x), float(y), float(_wrap(yaw)), occupied, posture))
    chairs = tuple(chairs)
    return Environment(seed=int(seed), chairs=chairs, table=table,
                       tabletop=_tabletop_items(scenario, table, int(seed)),
                       floor=_floor_items(scenario, table, chairs, int(seed)))


def _posture_draw(weights: dict[str, float], seed: int):
    """The postures of one environment's people, one call per occupied chair in chair order,
    from their own seed stream (the chairs and who sits do not depend on the weights). Only
    upright (the default) draws nothing."""
    names = [p for p in POSTURES if weights.get(p, 0.0) > 0]
    if names == ["upright"]:
        return lambda: "upright"
    p = np.array([weights[n] for n in names], dtype=float)
    rng = np.random.default_rng(np.random.SeedSequence([0x9057E, seed]))
    return lambda: names[int(rng.choice(len(names), p=p / p.sum()))]


def _floor_items(scenario: Scenario, table: TableGeometry, chairs: tuple[ChairPose, ...],
                 seed: int) -> tuple[FloorItem, ...]:
    """Bags behind seated guests' chairs and serving carts at free long-side seat slots
    (``scenario.floor_clutter``), from their own seed stream."""
    params = scenario.floor_clutter
    if params.bag_probability == 0.0 and params.carts[1] == 0:
        return ()
    rng = np.random.default_rng(np.random.SeedSequence([0xF100E, seed]))
    items = []
    bag_x = -(CHAIR_HALF_DEPTH + FLOOR_HALF_EXTENTS["bag"][0] + 0.03)
    for chair in chairs:
        along = rng.uniform(-0.1, 0.1)
        if chair.occupied and chair.posture != "standing" and rng.random() < params.bag_probability:
            # Behind the chair's back (chair frame: +x faces the table), the bag's long side
            # along the backrest.
            c, s = math.cos(chair.yaw), math.sin(chair.yaw)
            items.append(FloorItem("bag", float(chair.x + c * bag_x - s * along),
                                   float(chair.y + s * bag_x + c * along), float(chair.yaw)))
    pitch = scenario.environment.seat_pitch
    cx, cy = table.center
    hy = table.half[1]
    # A long-side slot is free when no side chair stands within half a pitch of it.
    free = [(x, side) for side in (-1.0, 1.0) for x in _side_slot_xs(table, pitch)
            if not any(abs(ch.x - x) < pitch / 2 and (ch.y - cy) * side > hy for ch in chairs)]
    lo, hi = params.carts
    count = min(int(rng.integers(lo, hi + 1)), len(free))
    for k in np.sort(rng.choice(len(free), size=count, replace=False)):
        x, side = free[int(k)]
        gap = rng.uniform(*params.cart_edge_gap_range)
        items.append(FloorItem("cart", float(x), float(cy + side * (hy + gap)), 0.0))
    return tuple(items)


def _tabletop_items(scenario: Scenario, table: TableGeometry, seed: int
                    ) -> tuple[TabletopItem, ...]:
    """Glasses at the place settings and centrepieces on the centre line (``scenario.tabletop``).

    Their own seed stream: the chairs of a seed do not depend on the clutter parameters.
    """
    params = scenario.tabletop
    lo_n, hi_n = params.centrepieces
    if params.glass_probability == 0.0 and hi_n == 0:
        return ()
    rng = np.random.default_rng(np.random.SeedSequence([0xC1077E, seed]))
    xs = _side_slot_xs(table, scenario.environment.seat_pitch)
    cx, cy = table.center
    hx, hy = table.half
    items = []
    for side in (-1.0, 1.0):
        # A diner on the south side (side -1) faces +y, so their right is +x; north: -x.
        right = -side
        for x in xs:
            along = rng.uniform(*params.glass_along_range)
            offset = min(rng.uniform(*params.glass_edge_offset_range), 2 * hy)
            if rng.random() < params.glass_probability:
                gx = float(np.clip(x + right * along, cx - hx + 0.05, cx + hx - 0.05))
                items.append(TabletopItem("glass", gx, float(cy + side * (hy - offset))))
    mids = 0.5 * (xs[:-1] + xs[1:])
    count = min(int(rng.integers(lo_n, hi_n + 1)), len(mids))
    for k in np.sort(rng.choice(len(mids), size=count, replace=False)):
        jitter = rng.uniform(-params.centrepiece_jitter, params.centrepiece_jitter)
        items.append(TabletopItem("centrepiece", float(mids[int(k)] + jitter), float(cy)))
    return tuple(items)


def sample_targets(scenario: Scenario, env: Environment, count: int, seed: int) -> np.ndarray:
    """Random unloading positions on the environment's table top.

    ``params.placement == "uniform"``: uniform on the table top, ``edge_margin`` from every
    edge. ``"seats"``: place settings, each in front of a different seat slot of a random long
    side (as many as the table has, at most), ``edge_offset_range`` in from that side's edge,
    jittered by ``along_jitter`` along it. Independent of the chairs: a chair may stand at the
    seat, which is what makes some place settings hard to reach from their own side.

    Args:
        scenario: Its ``targets`` parameters (and ``environment.seat_pitch``: the slots).
        env: The environment (its table).
        count: Number of targets.
        seed: Seed (with ``env.seed``) of the draw.

    Returns:
        (count, 3) world positions [x, y, z] on the table top.
    """
    params = scenario.targets
    rng = np.random.default_rng(np.random.SeedSequence([0x7A6E7, int(env.seed), int(seed)]))
    table = env.table
    if params.placement == "uniform":
        half = table.half - params.edge_margin
        xy = np.asarray(table.center) + rng.uniform(-half, half, size=(count, 2))
        return np.column_stack([xy, np.full(count, table.top_z)])
    if params.placement != "seats":
        raise ValueError(f"unknown target placement {params.placement!r}")
    xs = _side_slot_xs(table, scenario.environment.seat_pitch)
    slots = [(x, side) for side in (-1.0, 1.0) for x in xs]
    pick = rng.choice(len(slots), size=min(count, len(slots)), replace=False)
    lo, hi = params.edge_offset_range
    hx, hy = table.half
    out = []
    for k in pick:
        x, side = slots[int(k)]
        offset = min(rng.uniform(lo, hi), 2 * hy)
        x = float(np.clip(x + rng.uniform(-params.along_jitter, params.along_jitter),
                          table.center[0] - hx, table.center[0] + hx))
        out.append([x, table.center[1] + side * (hy - offset), table.top_z])
    return np.array(out, dtype=float).reshape(-1, 3)


def validate_target(env: Environment, target: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Checks a target is finite and on the table top; returns it as a (3,) array.

    Raises:
        ValueError: naming the problem (non-finite, wrong shape, off the table).
    """
    t = np.asarray(target, dtype=float).reshape(-1)
    if t.shape[0] == 2:
        t = np.append(t, env.table.top_z)
    if t.shape != (3,):
        raise ValueError(f"target must be [x, y] or [x, y, z], got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError(f"target has NaN/inf: {t}")
    if not env.table.contains_xy(t, margin):
        raise ValueError(f"target {t[:2]} is off the table (centre {env.table.center}, "
                         f"size {env.table.size}, margin {margin})")
    return t


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
