"""One trial: navigate to a 2D goal x, land at a noisy x', and try to unload at target y.

:class:`TrialWorld` holds everything one environment needs (planning RobotDiagram, collision
checker, occupancy map, navigator); build it once per worker and environment.
:func:`run_trial` is a pure function of ``(world, target, goal, seed)``.

Success requires, in order (the first that fails is the failure reason):

1. ``NAVIGATION_BLOCKED``: the goal pose (base + carried arm) is collision-free and reachable
   from the start on the inflated occupancy map;
2. ``BASE_COLLISION``: the landed pose x' = x + noise is collision-free;
3. ``UNREACHABLE``: some top-down placement of the object within ``unload_tolerance`` of y
   has a collision-free IK solution (place and pre-place poses);
4. ``NO_MOTION``: a collision-free arm path carry -> pre-place -> place exists.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from grop_drake.manipulation import ur5e_ik
from grop_drake.manipulation.collision import CollisionQueries
from grop_drake.manipulation.drake_ik import solve_top_down_ik_drake
from grop_drake.manipulation.motion import ArmMotionPlanner, MakeArmTrajectory
from grop_drake.world.navigation import NavigationError, Navigator, occupancy_map_from_plant
from grop_drake.world.planning_model import MakeCollisionChecker, MakePlanningDiagram
from grop_drake.world.robot import (
    MAX_REACH,
    Q_CARRY,
    TCP_FRAME,
    arm_joint_indices,
    base_joint_indices,
)
from grop_drake.world.scenario import Scenario, ScenarioError
from grop_drake.world.scenario_io import dump_scenario, scenario_from_yaml
from grop_drake.world.scene import Environment, validate_target
from grop_drake.world.tables import table_geometry


class FailureReason(enum.IntEnum):
    """Why a trial failed (NONE on success). Stored as int8 in datasets."""

    NONE = 0
    NAVIGATION_BLOCKED = 1
    BASE_COLLISION = 2
    UNREACHABLE = 3
    NO_MOTION = 4
    #: Physics judges only: the robot touched the world (on the drive or during the unload).
    ROBOT_CONTACT = 5
    #: Physics judges only: the released object did not come to rest upright on its target.
    PLACEMENT = 6


@dataclass(frozen=True)
class TrialOutcome:
    """Everything a trial produced.

    Attributes:
        success: Navigation and unloading both succeeded.
        reason: The first failure (FailureReason.NONE on success).
        goal: The commanded base pose x = [x, y, theta].
        landed: The landed pose x' (equal to goal when navigation was blocked).
        placed: Where the object was released [x, y, z] (None unless success).
        nav_distance: Path length start -> goal (m; inf when unreachable).
        arm_waypoints: (k, 6) arm path carry -> pre-place -> place (None unless success).
        arm_times: (k,) time stamps of the waypoints (s).
        base_path: (m, 2) base waypoints start -> goal, if requested.
        kinematic_success: The kinematic verdict of the same attempt, when a judge that also
            reports it decided ``success`` (:mod:`grop_drake.trials.judge`); None otherwise.
    """

    success: bool
    reason: FailureReason
    goal: np.ndarray
    landed: np.ndarray
    placed: np.ndarray | None = None
    nav_distance: float = math.inf
    arm_waypoints: np.ndarray | None = None
    arm_times: np.ndarray | None = None
    base_path: np.ndarray | None = None
    kinematic_success: bool | None = None

    def __repr__(self) -> str:
        status = "ok" if self.success else self.reason.name.lower()
        x = self.landed
        return f"TrialOutcome({status}, x'=({x[0]:.2f},{x[1]:.2f},{x[2]:.2f}))"

    @property
    def arm_duration(self) -> float:
        return 0.0 if self.arm_times is None else float(self.arm_times[-1] - self.arm_times[0])

    def nav_duration(self, velocity: float) -> float:
        return self.nav_distance / velocity

    def arm_trajectory(self):
        """The unload motion as a Drake PiecewisePolynomial (None unless success)."""
        if self.arm_waypoints is None:
            return None
        from pydrake.trajectories import PiecewisePolynomial

        return PiecewisePolynomial.FirstOrderHold(self.arm_times, self.arm_waypoints.T)


def X_WBase(pose: np.ndarray) -> RigidTransform:
    """Base pose in the world from planar [x, y, theta]."""
    return RigidTransform(RotationMatrix.MakeZRotation(float(pose[2])),
                          [float(pose[0]), float(pose[1]), 0.0])


def facing_heading(xy: np.ndarray, target: np.ndarray) -> float:
    """Heading that points the base at the target (how dataset goals are oriented)."""
    return math.atan2(float(target[1] - xy[1]), float(target[0] - xy[0]))


class TrialWorld:
    """Planning models of one environment, reused across trials.

    Args:
        scenario: World and parameters.
        environment: The chair configuration.
        start: Navigation start pose (default: ``scenario.robot_start``).
        reference_checks: Answer the collision checks with Drake's checker itself instead of
            :class:`~grop_drake.manipulation.collision.CollisionQueries`' faster query (the
            same answers; for comparisons and benchmarks).
        num_objects: Carried-object obstacles of the arm's checks (parked until
            :meth:`place_object` puts one where physics left it; a closed-loop executor's
            world).
    """

    def __init__(self, scenario: Scenario, environment: Environment,
                 start: np.ndarray | None = None, *, reference_checks: bool = False,
                 num_objects: int = 0):
        self.scenario = scenario
        self.environment = environment
        self.model = MakePlanningDiagram(scenario, environment, num_objects=num_objects)
        plant = self.model.plant
        self.plant = plant
        man = scenario.manipulation
        self.checker = MakeCollisionChecker(self.model, edge_step_size=man.edge_step)
        #: What answers the trials' collision checks (the checker's meaning, a faster query).
        self.collision = CollisionQueries(self.checker,
                                          use_scene_graph_query=not reference_checks)
        self._diagram_context = self.model.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self._diagram_context)
        scene_graph = self.model.diagram.scene_graph()
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(self._diagram_context))
        self.occupancy = occupancy_map_from_plant(plant, self.plant_context, query.inspector(),
                                               query, self.model.robot_instances, scenario)
        self.navigator = Navigator(self.occupancy)
        self.arm_indices = arm_joint_indices(plant, self.model.robot)
        self.base_indices = base_joint_indices(plant, self.model.robot)
        self.q_template = plant.GetPositions(self.plant_context).copy()
        self.motion = ArmMotionPlanner(self.collision, self.arm_indices, man.edge_step)
        self.tcp_frame = plant.GetFrameByName(TCP_FRAME, self.model.robot.gripper)
        arm_base = plant.GetBodyByName("ur_base_link", self.model.robot.arm)
        base = plant.GetBodyByName("base_link", self.model.robot.base)
        # The arm mount is a weld, so X_BaseArm is constant: read it from the model.
        self.X_BaseArm = plant.CalcRelativeTransform(self.plant_context, base.body_frame(),
                                                     arm_base.body_frame())
        start = scenario.robot_start if start is None else start
        self.start = self.occupancy.check_pose(start)
        self._goal_cache: dict[tuple[bytes, bytes], tuple[bool, float]] = {}
        #: Planner-side caches keyed by plain data (e.g. the ``near`` regions of targets);
        #: everything in it is a function of this world only.
        self.region_cache: dict = {}
        #: :func:`cached_trial`'s memo: trial outcomes keyed by their arguments.
        self.trial_cache: dict = {}
        #: What judges build on this world once and reuse (the physics judge's station),
        #: keyed by the judge's name; a function of this world only.
        self.companions: dict = {}

    def __repr__(self) -> str:
        return f"TrialWorld({self.environment!r}, {self.occupancy!r})"

    @property
    def num_objects(self) -> int:
        return len(self.model.objects)

    def place_object(self, k: int, X_WO: RigidTransform | None) -> None:
        """Makes object obstacle ``k`` stand at ``X_WO`` in every later check (None: parked
        out of the world again)."""
        body = self.model.objects[k]
        X = self.model.X_WParked(k) if X_WO is None else X_WO
        q = X.rotation().ToQuaternion()
        start = body.floating_positions_start()
        self.q_template[start:start + 7] = [q.w(), q.x(), q.y(), q.z(), *X.translation()]
        for cache in (self._goal_cache, self.region_cache, self.trial_cache):
            cache.clear()

    def q_full(self, base_pose: np.ndarray, q_arm: np.ndarray = Q_CARRY) -> np.ndarray:
        q = self.q_template.copy()
        q[self.base_indices] = base_pose
        q[self.arm_indices] = q_arm
        return q

    def base_free(self, base_pose: np.ndarray) -> bool:
        """True if the robot, arm in carry pose, is collision-free at ``base_pose``."""
        if not bool(self.occupancy.grid.inside(np.asarray(base_pose)[:2])):
            return False
        return self.collision.config_free(self.q_full(base_pose))

    def goal_check(self, start: np.ndarray, goal: np.ndarray) -> tuple[bool, float]:
        """(goal pose collision-free, path length start -> goal), cached per (start, goal):
        the N trials of a label cell share the goal."""
        key = (start.tobytes(), goal.tobytes())
        hit = self._goal_cache.get(key)
        if hit is None:
            free = self.base_free(goal)
            hit = (free, self.navigator.distance(start, goal) if free else math.inf)
            if len(self._goal_cache) >= 4096:
                self._goal_cache.clear()
            self._goal_cache[key] = hit
        return hit


def trial_rng(seed) -> np.random.Generator:
    """The one random stream of a trial seeded ``seed`` (an int or a sequence of ints): its
    landing-noise draw comes first, then the motion planner's seeds."""
    key = [int(v) for v in seed] if isinstance(seed, tuple | list) else [int(seed)]
    # SeedSequence ignores trailing zeros; the length and a tag keep (a, b) != (a, b, 0).
    return np.random.default_rng(np.random.SeedSequence([*key, len(key), 0x7B1A1]))


def noisy_landing(goal: np.ndarray, scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    """x' = x + e with the scenario's landing noise e (the first draw of a trial's stream)."""
    noise = scenario.noise
    if noise.kind == "none":
        return goal.copy()
    e = rng.standard_normal(3) * (noise.sigma_xy, noise.sigma_xy, noise.sigma_theta)
    return goal + e


@dataclass(frozen=True, eq=False)
class UnloadMotion:
    """A planned unload: where the object is released and the arm path carry -> pre-place ->
    place with its time stamps (s, from 0)."""

    placed: np.ndarray
    waypoints: np.ndarray
    times: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0])


def plan_unload(world: TrialWorld, target: np.ndarray, base_pose: np.ndarray,
                rng: np.random.Generator, ik_mode: str | None = None
                ) -> UnloadMotion | FailureReason:
    """The unload from a base standing at ``base_pose``: placement IK and a collision-free
    arm path (stages 3 and 4 of a trial), or the reason there is none (``UNREACHABLE``,
    ``NO_MOTION``). The trial model calls it at the noisy landing x'; the closed-loop executor
    at the pose where the simulated base stopped."""
    target = np.asarray(target, dtype=float)
    base_pose = np.asarray(base_pose, dtype=float)
    X_W0 = X_WBase(base_pose).multiply(world.X_BaseArm)
    world.motion.set_base(world.q_full(base_pose))
    mode = ik_mode or world.scenario.manipulation.ik_mode
    solve = _fast_placement if mode == "fast" else _reference_placement
    result = solve(world, target, base_pose, X_W0, rng)
    if isinstance(result, FailureReason):
        return result
    placed, waypoints = result
    traj = MakeArmTrajectory(waypoints, world.scenario.manipulation.velocity_scale)
    return UnloadMotion(placed, np.asarray(waypoints), np.asarray(traj.get_segment_times()))


def plan_reach(world: TrialWorld, p_tcp: np.ndarray, base_pose: np.ndarray,
               rng: np.random.Generator) -> UnloadMotion | FailureReason:
    """A top-down reach of the TCP to ``p_tcp`` (world frame) from a base at ``base_pose``:
    the same closed-form IK screen, collision checks and motion stage as an unload, for one
    point (the closed-loop executor's pick from the carry rack)."""
    base_pose = np.asarray(base_pose, dtype=float)
    p_tcp = np.asarray(p_tcp, dtype=float)
    X_W0 = X_WBase(base_pose).multiply(world.X_BaseArm)
    world.motion.set_base(world.q_full(base_pose))
    pairs = _free_pairs(world, p_tcp, X_W0.inverse().multiply(p_tcp))
    if pairs is None or not pairs:
        return FailureReason.UNREACHABLE
    result = _motion_stage(world, pairs, rng)
    if isinstance(result, FailureReason):
        return result
    _, waypoints = result
    traj = MakeArmTrajectory(waypoints, world.scenario.manipulation.velocity_scale)
    return UnloadMotion(p_tcp, np.asarray(waypoints), np.asarray(traj.get_segment_times()))


def _placement_candidates(world: TrialWorld, target: np.ndarray, X_W0: RigidTransform):
    """TCP positions (arm-base frame) to try: y itself, then y moved by the tolerance toward
    and away from the shoulder (the two points of the tolerance disc that are the easiest to
    reach when y is too far or too close)."""
    man = world.scenario.manipulation
    p_W = np.array([target[0], target[1], world.environment.table.top_z + man.place_height])
    shoulder = X_W0.translation()
    u = p_W[:2] - shoulder[:2]
    norm = np.linalg.norm(u)
    u = u / norm if norm > 1e-9 else np.array([1.0, 0.0])
    # Stay a little inside the tolerance so the object is unambiguously within it.
    r = 0.95 * man.unload_tolerance
    X_0W = X_W0.inverse()
    out = []
    for offset in (0.0, -r, r) if r > 0 else (0.0,):
        p = p_W.copy()
        p[:2] += offset * u
        out.append((p, X_0W.multiply(p)))
    return out


def run_trial(world: TrialWorld, target: np.ndarray, goal: np.ndarray, seed,
             *, record_path: bool = False, ik_mode: str | None = None,
             start: np.ndarray | None = None, noise: bool = True) -> TrialOutcome:
    """Runs one navigate-and-unload trial.

    Args:
        world: The environment's planning models.
        target: Unloading position y, [x, y] or [x, y, z] on the table top.
        goal: Navigation goal x = [x, y, theta] (world).
        seed: An int or a sequence of ints (e.g. ``(env, task, cell, trial)``); the only
            source of randomness.
        record_path: Also return the base path start -> goal.
        ik_mode: Override ``scenario.manipulation.ik_mode`` (``fast`` or ``reference``).
        start: Where the robot starts driving from (default: ``world.start``); episodes pass
            the previous landing pose.
        noise: False lands exactly at the goal (nominal plans, e.g. cost estimates).

    Raises:
        ValueError: target off the table or non-finite; NavigationError: goal outside the
        map or non-finite.
    """
    target = validate_target(world.environment, target)
    goal = world.occupancy.check_pose(goal)
    if goal.shape != (3,):
        raise NavigationError(f"goal must be [x, y, theta], got {goal}")
    start = world.start if start is None else world.occupancy.check_pose(start)
    rng = trial_rng(seed)

    free, distance = world.goal_check(start, goal)
    if not free or not math.isfinite(distance):
        return TrialOutcome(False, FailureReason.NAVIGATION_BLOCKED, goal, goal.copy())
    base_path = None
    if record_path:
        path = world.navigator.plan(start, goal)
        base_path = None if path is None else path.waypoints

    landed = noisy_landing(goal, world.scenario, rng) if noise else goal.copy()
    if not world.base_free(landed):
        return TrialOutcome(False, FailureReason.BASE_COLLISION, goal, landed,
                            nav_distance=distance, base_path=base_path)

    motion = plan_unload(world, target, landed, rng, ik_mode)
    if isinstance(motion, FailureReason):
        return TrialOutcome(False, motion, goal, landed, nav_distance=distance,
                            base_path=base_path)
    return TrialOutcome(True, FailureReason.NONE, goal, landed, placed=motion.placed,
                        nav_distance=distance, arm_waypoints=motion.waypoints,
                        arm_times=motion.times, base_path=base_path)


#: Bound of :attr:`TrialWorld.trial_cache` (entries; cleared when full).
_MAX_CACHED_TRIALS = 8192


def attempt_key(target, goal, seed, start=None) -> tuple:
    """A hashable key of one attempt's arguments (the memos of :func:`cached_trial` and of
    the physics judge)."""
    return (np.asarray(target, dtype=float).tobytes(), np.asarray(goal, dtype=float).tobytes(),
            None if start is None else np.asarray(start, dtype=float).tobytes(),
            tuple(int(v) for v in seed) if isinstance(seed, tuple | list) else int(seed))


def cached_trial(world: TrialWorld, target: np.ndarray, goal: np.ndarray, seed, *,
                 record_path: bool = False, start: np.ndarray | None = None,
                 noise: bool = True) -> TrialOutcome:
    """:func:`run_trial`, memoised on the world.

    A trial is a function of its arguments alone (the seed is its only randomness), so methods
    that send the robot to the same goal with the same seed -- the baselines share their goal
    streams, GROP and its closed loop their first round, every planner the noise-free unloads
    of the goals it costs -- share one outcome. Treat the outcome as read-only.
    """
    key = (*attempt_key(target, goal, seed, start), bool(record_path), bool(noise))
    cache = world.trial_cache
    hit = cache.get(key)
    if hit is None:
        hit = run_trial(world, target, goal, seed, record_path=record_path, start=start,
                        noise=noise)
        if len(cache) >= _MAX_CACHED_TRIALS:
            cache.clear()
        cache[key] = hit
    return hit


def _motion_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(1, 2**31 - 1))


def _finish(world: TrialWorld, q_place, q_pre, rng, simple_only: bool = False):
    """Plans carry -> pre-place -> place; returns waypoints or None."""
    if not world.motion.edge_free(q_pre, q_place):
        return None
    if simple_only:
        to_pre = world.motion.plan_simple(Q_CARRY, q_pre)
    else:
        to_pre = world.motion.plan(Q_CARRY, q_pre, seed=_motion_seed(rng),
                                   max_checks=world.scenario.manipulation.rrt_max_checks)
    return None if to_pre is None else [*to_pre, q_place]


def _fast_placement(world: TrialWorld, target, landed, X_W0, rng):
    """Closed-form IK screen + collision checks (the default, fast path)."""
    for p_W, p_0 in _placement_candidates(world, target, X_W0):
        free_pairs = _free_pairs(world, p_W, p_0)
        if free_pairs:
            return _motion_stage(world, free_pairs, rng)
    return FailureReason.UNREACHABLE


def _free_pairs(world: TrialWorld, p_W, p_0) -> list | None:
    """Collision-free (place, pre-place) IK pairs of one TCP point on the same branch (None:
    no IK at all)."""
    man = world.scenario.manipulation
    yaw = ur5e_ik.top_down_yaw(p_0)
    sols = ur5e_ik.select_solutions(ur5e_ik.ik_top_down(p_0, yaw), Q_CARRY)
    if len(sols) == 0:
        return None
    pres = ur5e_ik.ik_top_down(p_0 + (0.0, 0.0, man.approach_height), yaw)
    if len(pres) == 0:
        return None
    free_pairs = []
    for q in sols:
        pre = ur5e_ik.select_solutions(pres, q)
        if len(pre) == 0:
            continue
        q_pre = pre[0]
        if np.max(np.abs(q_pre - q)) > 0.6:
            continue  # not the same IK branch
        if world.motion.config_free(q) and world.motion.config_free(q_pre):
            free_pairs.append((p_W, q, q_pre))
    return free_pairs


def _motion_stage(world: TrialWorld, free_pairs, rng):
    """Shared by both IK modes: cheap paths on every IK branch first (ordered by distance to
    the carry pose), then RRT-Connect only on the preferred branch."""
    for p_W, q, q_pre in free_pairs:
        waypoints = _finish(world, q, q_pre, rng, simple_only=True)
        if waypoints is not None:
            return p_W, waypoints
    p_W, q, q_pre = free_pairs[0]
    waypoints = _finish(world, q, q_pre, rng)
    if waypoints is not None:
        return p_W, waypoints
    return FailureReason.NO_MOTION


def _reference_placement(world: TrialWorld, target, landed, X_W0, rng):
    """Drake numerical IK only (with a collision constraint): the trusted reference.

    Each seed is solved separately, so several IK branches can be found (the fast path
    enumerates all 8 in closed form); the motion stage is the same as the fast path's.
    """

    man = world.scenario.manipulation
    q_base = world.q_full(landed)
    seeds = [world.q_full(landed, q) for q in _reference_seeds(X_W0, target)]
    arm = world.arm_indices
    for p_W, _ in _placement_candidates(world, target, X_W0):
        found = []
        for seed in seeds:
            q_full = solve_top_down_ik_drake(world.plant, world.plant_context, world.tcp_frame,
                                         p_W, [seed], min_distance=1e-4,
                                         fixed_positions=q_base, arm_q_indices=arm)
            if q_full is None:
                continue
            q = ur5e_ik.select_solutions(q_full[arm][None, :], Q_CARRY)
            if len(q) == 0 or any(np.max(np.abs(q[0] - f)) < 1e-3 for f in found):
                continue
            found.append(q[0])
        pairs = []
        for q in found:
            pre_full = solve_top_down_ik_drake(
                world.plant, world.plant_context, world.tcp_frame,
                p_W + (0.0, 0.0, man.approach_height), [world.q_full(landed, q)],
                min_distance=1e-4, fixed_positions=q_base, arm_q_indices=arm)
            if pre_full is None:
                continue
            q_pre = pre_full[arm]
            if world.motion.config_free(q) and world.motion.config_free(q_pre):
                pairs.append((p_W, q, q_pre))
        if pairs:
            pairs.sort(key=lambda pair: float(np.sum((pair[1] - Q_CARRY) ** 2)))
            return _motion_stage(world, pairs, rng)
    return FailureReason.UNREACHABLE


def _reference_seeds(X_W0: RigidTransform, target: np.ndarray) -> list[np.ndarray]:
    """Generic arm seeds for Drake IK: pan toward the target, elbow up/down, wrist down."""
    p_0 = X_W0.inverse().multiply(np.array([target[0], target[1], X_W0.translation()[2]]))
    pan = math.atan2(p_0[1], p_0[0])
    seeds = [Q_CARRY.copy()]
    for pan_i in (pan + math.pi, pan):
        for lift, elbow in ((-1.2, 1.6), (-2.0, -1.6)):
            seeds.append(np.array([pan_i, lift, elbow, -math.pi / 2 - lift - elbow,
                                   -math.pi / 2, 0.0]))
    return [ur5e_ik.wrap_to_pi(s) for s in seeds]


def check_scenario_world(scenario: Scenario) -> None:
    """Checks what only a plant can tell about a scenario (cached per scenario).

    The banquet and loading tables exist (boxes of positive size, at yaw 0 or 180 deg, inside
    the room), the start pose and every loading pose are collision-free in the static world,
    reachable from the start, and every loading pose is within reach of the loading table's
    top.

    Raises:
        ScenarioError: naming the pose or table.
    """

    _check_scenario_world(dump_scenario(scenario))


@functools.lru_cache(maxsize=8)
def _check_scenario_world(scenario_yaml: str) -> None:

    scenario = scenario_from_yaml(scenario_yaml)
    banquet = table_geometry(scenario)
    loading = table_geometry(scenario, scenario.loading_table)
    xmin, xmax, ymin, ymax = scenario.room
    for name, table in ((scenario.banquet_table, banquet), (scenario.loading_table, loading)):
        lo = np.asarray(table.center) - 0.5 * np.asarray(table.size)
        hi = np.asarray(table.center) + 0.5 * np.asarray(table.size)
        if min(table.size) <= 0 or lo[0] < xmin or hi[0] > xmax or lo[1] < ymin \
                or hi[1] > ymax:
            raise ScenarioError(f"table {name!r} ({table.size[0]:g} x {table.size[1]:g} m at "
                                f"{np.round(table.center, 3).tolist()}) does not fit inside "
                                f"the room {list(scenario.room)}")
    if scenario.targets.placement == "seats" and \
            scenario.targets.edge_offset_range[1] > banquet.size[1]:
        raise ScenarioError(f"targets.edge_offset_range {scenario.targets.edge_offset_range} "
                            f"reaches past the far edge of the table {scenario.banquet_table!r} "
                            f"({banquet.size[1]:g} m wide)")
    try:
        world = TrialWorld(scenario, Environment(seed=0, chairs=(), table=banquet))
    except NavigationError as e:
        raise ScenarioError(f"robot_start {scenario.robot_start}: {e}") from e
    poses = {"robot_start": scenario.robot_start,
             **{f"loading_poses.{k}": v for k, v in scenario.loading_poses.items()}}
    for name, pose in poses.items():
        pose = np.asarray(pose, dtype=float)
        if not world.base_free(pose):
            raise ScenarioError(f"{name} {np.round(pose, 3).tolist()} is in collision (or "
                                f"outside the room) in the scenario's static world")
        if name != "robot_start":
            d = loading.distance_xy(pose[:2])
            if d > MAX_REACH:
                raise ScenarioError(f"{name} {np.round(pose, 3).tolist()} is {d:.2f} m from "
                                    f"the loading table {scenario.loading_table!r} (at most "
                                    f"{MAX_REACH} m: the arm cannot reach it)")
            if not np.isfinite(world.navigator.distance(world.start, pose)):
                raise ScenarioError(f"{name} {np.round(pose, 3).tolist()} cannot be reached "
                                    f"from robot_start {scenario.robot_start}")
