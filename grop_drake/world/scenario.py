"""Typed scenario description, loaded from YAML with ``yaml_load_typed``.

A scenario is everything that is fixed across the environments of one study: the static world
(model directives, and which of its models are the banquet table and the loading table), the
chair-generator parameters, the base-placement noise model, the camera, the label grid,
navigation and manipulation settings. It is the single source of truth for the world: every
field is read somewhere (``tests/world/test_scenario_scene.py`` checks that each one changes
something), unknown keys are rejected, and :meth:`Scenario.validate` checks every number for
finiteness and range. Geometry that lives in the models (the tables' size and pose) is read
from the plant (:func:`grop_drake.world.tables.table_geometry`), never restated in code.

Named variants live in ``models/sdf/*.scenarios.yaml``; every entry point layers
``--scenario_file``, ``--scenario_name`` and ``--scenario_text`` on top of the defaults below.
Loading, dumping, fingerprinting and overriding a scenario are
:mod:`grop_drake.world.scenario_io`'s.
"""

# No ``from __future__ import annotations``: yaml_load_typed reads the dataclass field types.
import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.multibody.parsing import ModelDirective

from grop_drake.errors import UserError

__all__ = ["BaselineParams", "CameraParams", "EnvironmentParams", "FloorClutterParams",
           "LabelGridParams", "ManipulationParams", "NavigationParams",
           "NoiseModel", "POSTURES", "Scenario", "ScenarioError",
           "SimulationParams", "SIMULATED_OBJECTS", "TabletopParams", "TargetParams",
           "world_aligned", "DEFAULT_SCENARIO_NAME"]

DEFAULT_SCENARIO_NAME = "banquet"
#: The seated people's postures (``environment.posture_weights``; the person model of each is
#: ``models/sdf/person.sdf`` for ``upright``, ``person_<posture>.sdf`` otherwise).
POSTURES = ("upright", "leaning", "reaching_left", "reaching_right", "turned", "standing")
#: The objects the simulated robot can carry (``models/sdf/<name>.sdf``).
SIMULATED_OBJECTS = ("cup", "plate")


class ScenarioError(UserError, ValueError):
    """A scenario that cannot be loaded or is inconsistent (the message names the field)."""


@dataclass
class EnvironmentParams:
    """Random chair (and seated-people) placement around the banquet table.

    Chairs stand at seat slots along both long sides (``seat_pitch`` apart) and at both ends
    of the scenario's actual banquet table. Each environment draws a chair count in
    [min_chairs, max_chairs], picks that many slots, and jitters each chair: distance of the
    seat centre from the table edge in ``edge_gap_range``, along-edge offset within
    +-``along_jitter``, yaw within +-``yaw_jitter``.
    """

    min_chairs: int = 3
    max_chairs: int = 10
    seat_pitch: float = 0.6
    edge_gap_range: list[float] = field(default_factory=lambda: [0.25, 0.75])
    along_jitter: float = 0.06
    yaw_jitter: float = 0.3
    end_chairs: bool = True
    people_probability: float = 0.0
    #: How the seated people sit: weights over the person models of
    #: :data:`grop_drake.world.scene.POSTURE_URIS` (``upright``, ``leaning``, ``reaching_left``,
    #: ``reaching_right``, ``turned``, ``standing``), normalised; each occupied chair draws one
    #: from its own seed stream. The YAML's map is merged with this default, so a family that
    #: wants fewer upright guests sets ``upright`` explicitly.
    posture_weights: dict[str, float] = field(default_factory=lambda: {"upright": 1.0})


@dataclass
class TabletopParams:
    """Clutter on the banquet table within the arm's workspace (none by default).

    Glasses: each seat slot of the two long sides (the place settings) gets a glass
    (``table_glass.sdf``) with probability ``glass_probability``, at the diner's right of the
    setting, ``glass_along_range`` along the edge from the slot and ``glass_edge_offset_range``
    in from the edge. Centrepieces (``centrepiece.sdf``): a count in ``centrepieces``
    ([min, max]) on the table's centre line, each midway between two adjacent seat slots
    (distinct), jittered by +-``centrepiece_jitter`` along the table. Drawn from their own seed
    stream, so an environment has the same chairs with and without clutter.
    """

    glass_probability: float = 0.0
    glass_along_range: list[float] = field(default_factory=lambda: [0.06, 0.14])
    glass_edge_offset_range: list[float] = field(default_factory=lambda: [0.25, 0.45])
    centrepieces: list[int] = field(default_factory=lambda: [0, 0])
    centrepiece_jitter: float = 0.05


@dataclass
class FloorClutterParams:
    """Clutter on the floor of the hall, around the chairs (none by default).

    Bags (``floor_bag.sdf``): each seated guest (not a standing one) has a bag on the floor
    behind their chair with probability ``bag_probability``. Serving carts
    (``serving_cart.sdf``): a count in ``carts`` ([min, max]), each parked parallel to a long
    side at a seat slot that has no chair, its centre ``cart_edge_gap_range`` from the edge.
    Drawn from their own seed stream (the chairs of a seed do not depend on them).
    """

    bag_probability: float = 0.0
    carts: list[int] = field(default_factory=lambda: [0, 0])
    cart_edge_gap_range: list[float] = field(default_factory=lambda: [0.55, 0.75])


@dataclass
class TargetParams:
    """Where the unloading targets of a task lie on the banquet table.

    ``placement``: ``seats`` (default: place settings -- in front of a seat slot of one of the
    two long sides, the slots the chairs use, ends excluded, ``edge_offset_range`` in from
    that side's edge, jittered by +-``along_jitter`` along it; the targets of one draw sit at
    distinct seats) or ``uniform`` (uniformly on the table top, ``edge_margin`` from every
    edge). A task's targets are at least ``min_separation`` apart. The paper scores "whether
    each seat of the table is set up"; the offset range is calibrated on the baselines
    (BUILD-notes.md, "World calibration").
    """

    placement: str = "seats"
    edge_margin: float = 0.1
    edge_offset_range: list[float] = field(default_factory=lambda: [0.20, 0.45])
    along_jitter: float = 0.05
    min_separation: float = 0.5


@dataclass
class BaselineParams:
    """How the paper's baselines read "randomly sampling an obstacle-free position that is
    close to the unloading position": close is a base centre within ``reach_radius`` (m) of the
    target (calibrated on the baselines; 0.85 m is the UR5e's nominal reach).

    The inverse-reachability rival's engineering parameters
    (:class:`~grop_drake.planning.reachability.IrmEvaluator`; fitted on training labels by
    :mod:`grop_drake.studies.rival_fit`, as Psi is trained on them): ``irm_clearance`` (m), the
    base's extra clearance in its footprint check (a pose counts as free only if it is also
    free shifted by this much forward, back and to either side), and ``irm_noise_scale``, the
    factor on the landing noise ``noise.sigma_xy`` it convolves with."""

    reach_radius: float = 0.85
    irm_clearance: float = 0.0
    irm_noise_scale: float = 1.0


@dataclass
class NoiseModel:
    """Base-placement noise: the landed pose x' = x + e, e ~ N(0, diag(sxy^2, sxy^2, sth^2)).

    ``kind`` is ``gaussian`` (default) or ``none`` (exact placement, for debugging).
    """

    kind: str = "gaussian"
    #: Calibrated on the baselines (BUILD-notes.md); 0.05 m is a well-localised base.
    sigma_xy: float = 0.05
    sigma_theta: float = 0.10


@dataclass
class CameraParams:
    """Ceiling camera that renders the top-down image IM^y centred above a target y.

    The image's columns (u, ``width``) run along world +y (across the banquet table) and its
    rows (v, ``height``) along world +x (along the table). ``meters_per_pixel`` holds on the
    floor plane; the camera is ``height_above_floor`` metres up, so the view is nearly
    orthographic (parallax at table height is (0.75 / height) of the offset from the centre).
    """

    width: int = 64
    height: int = 32
    meters_per_pixel: float = 0.0625
    height_above_floor: float = 40.0


@dataclass
class LabelGridParams:
    """Grid of candidate base positions x around a target y (the label heatmap's cells).

    ``cols`` cells across the table (world y) at ``pitch_across``, ``rows`` cells along it
    (world x) at ``pitch_along``, centred on y. Defaults: 24 x 8 as in the paper.
    """

    cols: int = 24
    rows: int = 8
    pitch_across: float = 0.125
    pitch_along: float = 0.25


@dataclass
class NavigationParams:
    """Occupancy map and travel-time model."""

    resolution: float = 0.05
    #: Obstacles are inflated by this radius for path planning (the base's inscribed radius
    #: plus a margin); goal and landing poses are checked against the exact footprint.
    inflation_radius: float = 0.23
    #: Heights of the band of obstacle geometry that blocks the base (floor to arm mount).
    obstacle_z_range: list[float] = field(default_factory=lambda: [0.02, 0.70])
    velocity: float = 0.6


@dataclass
class ManipulationParams:
    """Unload action: top-down placement within ``unload_tolerance`` of the target."""

    unload_tolerance: float = 0.1
    #: TCP height above the table top when the object is released.
    place_height: float = 0.10
    #: Pre-place waypoint height above the place pose.
    approach_height: float = 0.10
    #: Joint-space step for collision checking of arm edges (rad).
    edge_step: float = 0.05
    #: Budget of the RRT-Connect fallback, in collision checks (deterministic, unlike time).
    rrt_max_checks: int = 4000
    #: ``fast`` (closed-form IK screen + checks) or ``reference`` (Drake IK only).
    ik_mode: str = "fast"
    #: Scale applied to the UR5e velocity limits when timing arm trajectories.
    velocity_scale: float = 0.5


@dataclass
class SimulationParams:
    """The simulated station (:class:`grop_drake.station.GropStation`).

    ``time_step``: the discrete MultibodyPlant's period (s; SAP contact). ``object``: the
    model the robot carries (``cup`` or ``plate``, from ``models/sdf``). ``settle_time``: how
    long the executor waits after each base arrival and after each release (s) before the
    next motion, so the base has stopped and the object has come to rest.
    """

    time_step: float = 0.004
    object: str = "cup"
    settle_time: float = 0.5


@dataclass
class Scenario:
    """Everything that defines a GROP study world except the per-environment randomness."""

    #: Static world (banquet table, loading table, floor, fixed obstacles).
    directives: list[ModelDirective] = field(default_factory=list)
    #: Extra ``package.xml`` files the directives need (absolute, or relative to the
    #: scenario file), besides ``package://grop_drake``.
    package_xmls: list[str] = field(default_factory=list)
    #: The model instance (added by the directives) that is the banquet table: its collision
    #: boxes give the table's pose and size (chairs, targets and sides are relative to it).
    banquet_table: str = "banquet_table"
    #: The model instance at which the objects are loaded; every loading pose must be within
    #: reach of its top.
    loading_table: str = "loading_table"
    #: Room bounds [xmin, xmax, ymin, ymax] (m); outside is occupied.
    room: list[float] = field(default_factory=lambda: [-4.5, 4.5, -4.5, 3.0])
    #: Robot start pose [x, y, theta].
    robot_start: list[float] = field(default_factory=lambda: [-1.2, -2.4, -math.pi / 2])
    #: Named loading poses [x, y, theta] beside the loading table.
    loading_poses: dict[str, list[float]] = field(
        default_factory=lambda: {"south": [-1.2, -2.4, -math.pi / 2]}
    )
    environment: EnvironmentParams = field(default_factory=EnvironmentParams)
    tabletop: TabletopParams = field(default_factory=TabletopParams)
    floor_clutter: FloorClutterParams = field(default_factory=FloorClutterParams)
    targets: TargetParams = field(default_factory=TargetParams)
    baselines: BaselineParams = field(default_factory=BaselineParams)
    noise: NoiseModel = field(default_factory=NoiseModel)
    camera: CameraParams = field(default_factory=CameraParams)
    label_grid: LabelGridParams = field(default_factory=LabelGridParams)
    navigation: NavigationParams = field(default_factory=NavigationParams)
    manipulation: ManipulationParams = field(default_factory=ManipulationParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)

    def validate(self) -> "Scenario":
        """Raises ScenarioError naming the first bad field; returns self.

        Checks types, finiteness and ranges of every field (geometry that needs a plant, e.g.
        that the start pose is collision-free, is checked when the world is built:
        :func:`grop_drake.trials.trial.check_scenario_world`).
        """
        _room(self.room)
        _pose("robot_start", self.robot_start)
        _check(isinstance(self.loading_poses, dict) and len(self.loading_poses) > 0,
               "loading_poses: need at least one named loading pose")
        for name, pose in self.loading_poses.items():
            _pose(f"loading_poses.{name}", pose)
        for key in ("banquet_table", "loading_table"):
            value = getattr(self, key)
            _check(isinstance(value, str) and value.strip() != "",
                   f"{key} must name a model instance of the directives, got {value!r}")
        _table_welds(self)
        for xml in self.package_xmls:
            _check(Path(xml).is_file(), f"package_xmls: {xml} is not a file")
        env = self.environment
        _int("environment.min_chairs", env.min_chairs, 0, 1000)
        _int("environment.max_chairs", env.max_chairs, 0, 1000)
        _check(env.min_chairs <= env.max_chairs,
               f"environment: need min_chairs <= max_chairs, got {env.min_chairs}, "
               f"{env.max_chairs}")
        _number("environment.seat_pitch", env.seat_pitch, 0.2, 5.0)
        _range("environment.edge_gap_range", env.edge_gap_range, 0.0, 5.0)
        _number("environment.along_jitter", env.along_jitter, 0.0, 1.0)
        _number("environment.yaw_jitter", env.yaw_jitter, 0.0, math.pi)
        _check(isinstance(env.end_chairs, bool), "environment.end_chairs must be true/false")
        _number("environment.people_probability", env.people_probability, 0.0, 1.0)
        weights = env.posture_weights
        _check(isinstance(weights, dict) and set(weights) <= set(POSTURES)
               and all(_is_number(w) and math.isfinite(w) and w >= 0 for w in weights.values())
               and sum(weights.values()) > 0,
               f"environment.posture_weights must map postures ({', '.join(POSTURES)}) to "
               f"weights >= 0 with a positive sum, got {weights!r}")
        top = self.tabletop
        _number("tabletop.glass_probability", top.glass_probability, 0.0, 1.0)
        _range("tabletop.glass_along_range", top.glass_along_range, 0.0, env.seat_pitch / 2)
        _range("tabletop.glass_edge_offset_range", top.glass_edge_offset_range, 0.0, 2.0)
        _count_range("tabletop.centrepieces", top.centrepieces)
        _number("tabletop.centrepiece_jitter", top.centrepiece_jitter, 0.0, env.seat_pitch / 4)
        floor = self.floor_clutter
        _number("floor_clutter.bag_probability", floor.bag_probability, 0.0, 1.0)
        _count_range("floor_clutter.carts", floor.carts)
        _range("floor_clutter.cart_edge_gap_range", floor.cart_edge_gap_range, 0.0, 5.0)
        tg = self.targets
        _check(tg.placement in ("uniform", "seats"),
               f"targets.placement must be 'uniform' or 'seats', got {tg.placement!r}")
        _number("targets.edge_margin", tg.edge_margin, 0.0, 1.0)
        _range("targets.edge_offset_range", tg.edge_offset_range, 0.0, 2.0)
        _number("targets.along_jitter", tg.along_jitter, 0.0, env.seat_pitch / 2)
        _number("targets.min_separation", tg.min_separation, 0.0, 5.0)
        _number("baselines.reach_radius", self.baselines.reach_radius, 0.1, 5.0)
        _number("baselines.irm_clearance", self.baselines.irm_clearance, 0.0, 0.5)
        _number("baselines.irm_noise_scale", self.baselines.irm_noise_scale, 0.0, 5.0)
        noise = self.noise
        _check(noise.kind in ("gaussian", "none"),
               f"noise.kind must be 'gaussian' or 'none', got {noise.kind!r}")
        _number("noise.sigma_xy", noise.sigma_xy, 0.0, 1.0)
        _number("noise.sigma_theta", noise.sigma_theta, 0.0, math.pi)
        cam = self.camera
        _int("camera.width", cam.width, 1, 4096)
        _int("camera.height", cam.height, 1, 4096)
        _number("camera.meters_per_pixel", cam.meters_per_pixel, 1e-4, 10.0, open_low=True)
        _number("camera.height_above_floor", cam.height_above_floor, 2.0, 1000.0,
                open_low=True)
        grid = self.label_grid
        _int("label_grid.cols", grid.cols, 1, 1000)
        _int("label_grid.rows", grid.rows, 1, 1000)
        _number("label_grid.pitch_across", grid.pitch_across, 1e-3, 10.0)
        _number("label_grid.pitch_along", grid.pitch_along, 1e-3, 10.0)
        nav = self.navigation
        _number("navigation.resolution", nav.resolution, 0.005, 1.0)
        _number("navigation.inflation_radius", nav.inflation_radius, 0.0, 2.0)
        _range("navigation.obstacle_z_range", nav.obstacle_z_range, -1.0, 10.0, strict=True)
        _number("navigation.velocity", nav.velocity, 1e-3, 100.0)
        cells = ((self.room[1] - self.room[0]) * (self.room[3] - self.room[2])
                 / nav.resolution ** 2)
        _check(cells <= 4e7, f"navigation.resolution {nav.resolution} m over the room "
                             f"{self.room} makes {cells:.3g} map cells (at most 4e7)")
        man = self.manipulation
        _number("manipulation.unload_tolerance", man.unload_tolerance, 0.0, 1.0)
        _number("manipulation.place_height", man.place_height, 0.0, 1.0)
        _number("manipulation.approach_height", man.approach_height, 0.0, 1.0)
        _number("manipulation.edge_step", man.edge_step, 1e-3, 1.0)
        _int("manipulation.rrt_max_checks", man.rrt_max_checks, 0, 10_000_000)
        _check(man.ik_mode in ("fast", "reference"),
               f"manipulation.ik_mode must be 'fast' or 'reference', got {man.ik_mode!r}")
        _number("manipulation.velocity_scale", man.velocity_scale, 1e-3, 1.0)
        sim = self.simulation
        _number("simulation.time_step", sim.time_step, 1e-4, 0.01)
        _check(sim.object in SIMULATED_OBJECTS,
               f"simulation.object must be one of {', '.join(SIMULATED_OBJECTS)}, got "
               f"{sim.object!r}")
        _number("simulation.settle_time", sim.settle_time, 0.0, 10.0)
        return self


# ------------------------------------------------------------------------------ checks
def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ScenarioError(message)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _number(name: str, value, lo: float, hi: float, *, open_low: bool = False) -> None:
    ok = _is_number(value) and math.isfinite(value) and lo <= value <= hi
    if ok and open_low:
        ok = value > lo
    low = f"> {lo}" if open_low else f">= {lo}"
    _check(ok, f"{name} must be a finite number {low} and <= {hi}, got {value!r}")


def _int(name: str, value, lo: int, hi: int) -> None:
    _check(isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi,
           f"{name} must be an integer in [{lo}, {hi}], got {value!r}")


def _range(name: str, value, lo: float, hi: float, *, strict: bool = False) -> None:
    ok = (isinstance(value, list | tuple) and len(value) == 2
          and all(_is_number(v) and math.isfinite(v) and lo <= v <= hi for v in value))
    ok = ok and (value[0] < value[1] if strict else value[0] <= value[1])
    order = "<" if strict else "<="
    _check(ok, f"{name} must be [low, high] with {lo} <= low {order} high <= {hi}, got "
               f"{value!r}")


def _count_range(name: str, value) -> None:
    _check(isinstance(value, list | tuple) and len(value) == 2
           and all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 1000
                   for v in value) and value[0] <= value[1],
           f"{name} must be [min, max] integers with 0 <= min <= max, got {value!r}")


def _pose(name: str, pose) -> None:
    _check(isinstance(pose, list | tuple) and len(pose) == 3
           and all(_is_number(v) and math.isfinite(v) for v in pose),
           f"pose {name!r} must be 3 finite numbers [x, y, theta], got {pose!r}")


def world_aligned(R) -> bool:
    """Whether a rotation matrix keeps each world axis on itself (|R| = I within 1e-6): the
    only table poses whose sides and label grid lie in world axes (yaw 0 or 180 deg)."""
    return all(abs(abs(R[i][j]) - (1.0 if i == j else 0.0)) <= 1e-6
               for i in range(3) for j in range(3))


def _table_welds(scenario: "Scenario") -> None:
    """Refuses a table welded with a yaw other than 0 or 180 deg (or tilted) at load time.

    The table's sides (north/south: its long edges), the chairs' slots and the label grid are
    laid out in world axes, so a rotated table would fail only when its world is built
    (:func:`grop_drake.world.tables.table_geometry` also refuses a rotation inside the model
    file, which only a plant can read)."""
    tables = (scenario.banquet_table, scenario.loading_table)
    for directive in scenario.directives:
        weld = directive.add_weld
        if weld is None or weld.X_PC is None or not weld.X_PC.IsDeterministic():
            continue
        model = weld.child.split("::")[0]
        if model not in tables:
            continue
        R = weld.X_PC.GetDeterministicValue().rotation().matrix()
        if not world_aligned(R):
            yaw = math.degrees(math.atan2(R[1][0], R[0][0]))
            raise ScenarioError(
                f"directives: table {model!r} is welded rotated (yaw {yaw:.1f} deg, or "
                f"tilted); only yaw 0 or 180 deg is supported (sides and label grid are in "
                f"world axes): for a table turned by 90 deg, swap its box's length and width")


def _room(room) -> None:
    _check(isinstance(room, list | tuple) and len(room) == 4
           and all(_is_number(v) and math.isfinite(v) for v in room)
           and room[0] < room[1] and room[2] < room[3],
           f"room must be 4 finite numbers [xmin, xmax, ymin, ymax] with min < max, got {room}")
