"""Typed scenario description, loaded from YAML with ``yaml_load_typed``.

A scenario is everything that is fixed across the environments of one study: the static world
(model directives), the chair-generator parameters, the base-placement noise model, the camera,
the label grid, navigation and manipulation settings. Named variants live in
``models/sdf/*.scenarios.yaml``; every entry point layers ``--scenario_file``,
``--scenario_name`` and ``--scenario_text`` on top of the defaults below.
"""


import argparse
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.parsing import ModelDirective

from grop_drake.models import MODELS_DIR

#: The scenario file shipped with the package.
DEFAULT_SCENARIO_FILE = MODELS_DIR / "grop.scenarios.yaml"
DEFAULT_SCENARIO_NAME = "banquet"


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or is inconsistent."""


@dataclass
class EnvironmentParams:
    """Random chair (and seated-people) placement around the banquet table.

    Chairs stand at seat slots along both long sides (``seat_pitch`` apart) and at both ends.
    Each environment draws a chair count in [min_chairs, max_chairs], picks that many slots,
    and jitters each chair: distance of the seat centre from the table edge in
    ``edge_gap_range``, along-edge offset within +-``along_jitter``, yaw within +-``yaw_jitter``.
    """

    min_chairs: int = 3
    max_chairs: int = 10
    seat_pitch: float = 0.6
    edge_gap_range: list[float] = field(default_factory=lambda: [0.25, 0.75])
    along_jitter: float = 0.06
    yaw_jitter: float = 0.3
    end_chairs: bool = True
    people_probability: float = 0.0


@dataclass
class NoiseModel:
    """Base-placement noise: the landed pose x' = x + e, e ~ N(0, diag(sxy^2, sxy^2, sth^2)).

    ``kind`` is ``gaussian`` (default) or ``none`` (exact placement, for debugging).
    """

    kind: str = "gaussian"
    sigma_xy: float = 0.10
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
class Scenario:
    """Everything that defines a GROP study world except the per-environment randomness."""

    #: Static world (banquet table, loading table, floor, fixed obstacles).
    directives: list[ModelDirective] = field(default_factory=list)
    banquet_table: str = "banquet_table"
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
    noise: NoiseModel = field(default_factory=NoiseModel)
    camera: CameraParams = field(default_factory=CameraParams)
    label_grid: LabelGridParams = field(default_factory=LabelGridParams)
    navigation: NavigationParams = field(default_factory=NavigationParams)
    manipulation: ManipulationParams = field(default_factory=ManipulationParams)

    def validate(self) -> "Scenario":
        """Raises ScenarioError naming the first inconsistent field; returns self."""
        _check(len(self.room) == 4 and self.room[0] < self.room[1] and self.room[2] < self.room[3],
               f"room must be [xmin, xmax, ymin, ymax] with min < max, got {self.room}")
        _check(len(self.robot_start) == 3, f"robot_start must be [x, y, theta], got "
               f"{self.robot_start}")
        for name, pose in {"robot_start": self.robot_start, **self.loading_poses}.items():
            _check(len(pose) == 3 and all(math.isfinite(v) for v in pose),
                   f"pose {name!r} must be 3 finite numbers, got {pose}")
        env = self.environment
        _check(0 <= env.min_chairs <= env.max_chairs,
               f"environment: need 0 <= min_chairs <= max_chairs, got {env.min_chairs}, "
               f"{env.max_chairs}")
        _check(len(env.edge_gap_range) == 2 and env.edge_gap_range[0] <= env.edge_gap_range[1],
               f"environment.edge_gap_range must be [lo, hi], got {env.edge_gap_range}")
        _check(0.0 <= env.people_probability <= 1.0, "environment.people_probability in [0, 1]")
        _check(self.noise.kind in ("gaussian", "none"),
               f"noise.kind must be 'gaussian' or 'none', got {self.noise.kind!r}")
        _check(self.noise.sigma_xy >= 0 and self.noise.sigma_theta >= 0, "noise sigmas >= 0")
        cam = self.camera
        _check(cam.width > 0 and cam.height > 0 and cam.meters_per_pixel > 0
               and cam.height_above_floor > 2.0, f"camera parameters invalid: {cam}")
        grid = self.label_grid
        _check(grid.cols > 0 and grid.rows > 0 and grid.pitch_across > 0 and grid.pitch_along > 0,
               f"label_grid parameters invalid: {grid}")
        nav = self.navigation
        _check(nav.resolution > 0 and nav.velocity > 0 and nav.inflation_radius >= 0,
               f"navigation parameters invalid: {nav}")
        man = self.manipulation
        _check(man.ik_mode in ("fast", "reference"),
               f"manipulation.ik_mode must be 'fast' or 'reference', got {man.ik_mode!r}")
        _check(man.unload_tolerance >= 0 and man.edge_step > 0 and man.velocity_scale > 0
               and man.rrt_max_checks >= 0,
               f"manipulation parameters invalid: {man}")
        return self


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise ScenarioError(message)


def LoadScenario(
    *,
    filename: str | Path | None = None,
    scenario_name: str | None = None,
    scenario_text: str = "{}",
) -> Scenario:
    """Loads a Scenario: defaults, then ``filename[scenario_name]``, then ``scenario_text``.

    Args:
        filename: A ``*.scenarios.yaml`` file (a map of names to scenarios). Defaults to the
            shipped ``grop.scenarios.yaml`` when ``scenario_name`` is given.
        scenario_name: The entry in ``filename``; defaults to ``banquet``.
        scenario_text: YAML applied on top (e.g. ``"{noise: {sigma_xy: 0.05}}"``).

    Raises:
        ScenarioError: on an unknown file, name or key, or inconsistent values.
    """
    filename = Path(filename) if filename is not None else DEFAULT_SCENARIO_FILE
    scenario_name = scenario_name or DEFAULT_SCENARIO_NAME
    if not filename.is_file():
        raise ScenarioError(f"scenario file not found: {filename}")
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(filename),
                                   child_name=scenario_name, defaults=Scenario())
    except (RuntimeError, KeyError) as e:
        raise ScenarioError(f"{filename} [{scenario_name}]: {e!s}") from e
    if scenario_text.strip():
        try:
            scenario = yaml_load_typed(schema=Scenario, data=scenario_text, defaults=scenario)
        except RuntimeError as e:
            raise ScenarioError(f"--scenario_text: {e}") from e
    return scenario.validate()


def dump_scenario(scenario: Scenario) -> str:
    """The scenario as YAML text (round-trips through LoadScenario)."""
    return yaml_dump_typed(scenario)


def add_scenario_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds the layered ``--scenario_file/--scenario_name/--scenario_text`` flags."""
    parser.add_argument("--scenario_file", default=None,
                        help=f"a *.scenarios.yaml file (default: {DEFAULT_SCENARIO_FILE.name})")
    parser.add_argument("--scenario_name", default=None,
                        help=f"entry in the scenario file (default: {DEFAULT_SCENARIO_NAME})")
    parser.add_argument("--scenario_text", default="{}",
                        help="YAML overrides applied last, e.g. '{noise: {sigma_xy: 0.05}}'")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Loads the scenario named by the flags of add_scenario_arguments."""
    return LoadScenario(filename=args.scenario_file, scenario_name=args.scenario_name,
                        scenario_text=args.scenario_text)


def scenario_fingerprint(scenario: Scenario) -> str:
    """A stable sha256 of the scenario's YAML (for dataset manifests)."""
    import hashlib

    return hashlib.sha256(dump_scenario(scenario).encode()).hexdigest()


def replace(scenario: Scenario, **changes) -> Scenario:
    """``dataclasses.replace`` re-exported for convenience (returns a validated copy)."""
    return dataclasses.replace(scenario, **changes).validate()
