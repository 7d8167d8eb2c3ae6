"""Replays trials and episodes in Meshcat and saves them as self-contained HTML.

A replay is a sequence of robot configurations over time (base driving along its path, then
the arm's unload motion) published through the station's MeshcatVisualizer while it records;
``meshcat.StaticHtml()`` then gives one HTML file that plays the animation offline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from grop_drake.fileio import write_text
from grop_drake.world.robot import Q_CARRY, arm_joint_indices, base_joint_indices


@dataclass
class RobotTimeline:
    """Piecewise-linear robot motion: times (k,), base poses (k, 3), arm configurations (k, 6)."""

    times: list[float] = field(default_factory=list)
    base: list[np.ndarray] = field(default_factory=list)
    arm: list[np.ndarray] = field(default_factory=list)

    @property
    def end_time(self) -> float:
        return self.times[-1] if self.times else 0.0

    def append(self, t: float, base: np.ndarray, arm: np.ndarray) -> None:
        self.times.append(float(t))
        self.base.append(np.asarray(base, dtype=float).copy())
        self.arm.append(np.asarray(arm, dtype=float).copy())

    def add_base_path(self, waypoints: np.ndarray, theta_end: float, velocity: float,
                      arm: np.ndarray = Q_CARRY) -> None:
        """Drives along 2D waypoints at ``velocity``, heading along the path, then turns to
        ``theta_end``."""
        t = self.end_time
        pts = np.asarray(waypoints, dtype=float)
        theta = self.base[-1][2] if self.base else theta_end
        if not self.times:
            self.append(t, [pts[0, 0], pts[0, 1], theta], arm)
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            d = float(np.linalg.norm(b - a))
            if d < 1e-6:
                continue
            heading = float(np.arctan2(b[1] - a[1], b[0] - a[0]))
            heading = theta + (heading - theta + np.pi) % (2 * np.pi) - np.pi
            t += 0.3
            self.append(t, [a[0], a[1], heading], arm)
            t += d / velocity
            self.append(t, [b[0], b[1], heading], arm)
            theta = heading
        end = theta + (theta_end - theta + np.pi) % (2 * np.pi) - np.pi
        self.append(t + 0.5, [pts[-1, 0], pts[-1, 1], end], arm)

    def add_base_jump(self, pose: np.ndarray, duration: float = 0.4,
                      arm: np.ndarray = Q_CARRY) -> None:
        """Moves the base to ``pose`` (e.g. the noisy landing) over ``duration``."""
        self.append(self.end_time + duration, pose, arm)

    def add_arm_path(self, times: np.ndarray, waypoints: np.ndarray) -> None:
        """Plays an arm trajectory (its own time stamps) at the current base pose."""
        base = self.base[-1]
        t0 = self.end_time - float(times[0])
        for t, q in zip(times, waypoints, strict=True):
            self.append(t0 + float(t), base, q)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        times = np.asarray(self.times)
        k = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1))
        if k >= len(times) - 1:
            return self.base[-1], self.arm[-1]
        s = (t - times[k]) / max(times[k + 1] - times[k], 1e-9)
        return (self.base[k] + s * (self.base[k + 1] - self.base[k]),
                self.arm[k] + s * (self.arm[k + 1] - self.arm[k]))


def trial_timeline(outcome, start: np.ndarray, velocity: float) -> RobotTimeline:
    """The timeline of one trial: drive to the goal, land noisily, unload (if it succeeded)."""
    timeline = RobotTimeline()
    path = outcome.base_path
    if path is None:
        path = np.array([start[:2], outcome.goal[:2]])
    timeline.add_base_path(path, float(outcome.goal[2]), velocity)
    timeline.add_base_jump(outcome.landed)
    if outcome.success:
        timeline.add_arm_path(outcome.arm_times, outcome.arm_waypoints)
        timeline.append(timeline.end_time + 0.5, timeline.base[-1], timeline.arm[-1])
    return timeline


def publish_timeline(diagram, plant, robot, timeline: RobotTimeline, meshcat,
                    frame_rate: float = 30.0) -> None:
    """Records the timeline through the diagram's MeshcatVisualizer and publishes it."""
    from pydrake.geometry import MeshcatVisualizer

    visualizer = next(s for s in diagram.GetSystems() if isinstance(s, MeshcatVisualizer))
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    base_idx = base_joint_indices(plant, robot)
    arm_idx = arm_joint_indices(plant, robot)
    q = plant.GetPositions(plant_context)
    visualizer.StartRecording(set_transforms_while_recording=False)
    for t in np.arange(0.0, timeline.end_time + 1e-9, 1.0 / frame_rate):
        base, arm = timeline.sample(t)
        q[base_idx] = base
        q[arm_idx] = arm
        plant.SetPositions(plant_context, q)
        context.SetTime(float(t))
        diagram.ForcedPublish(context)
    visualizer.StopRecording()
    visualizer.PublishRecording()


def mark_point(meshcat, path: str, p_W: np.ndarray, rgba=(0.1, 0.3, 1.0, 1.0),
              radius: float = 0.04) -> None:
    """A small sphere in Meshcat (targets, goals, landing points)."""
    from pydrake.geometry import Rgba, Sphere
    from pydrake.math import RigidTransform

    meshcat.SetObject(path, Sphere(radius), Rgba(*rgba))
    p = np.asarray(p_W, dtype=float)
    if p.shape[0] == 2:
        p = np.append(p, 0.02)
    meshcat.SetTransform(path, RigidTransform(p))


def save_static_html(meshcat, path: str | Path) -> Path:
    """Writes ``meshcat.StaticHtml()`` atomically (a uniquely named temporary file in the same
    folder, removed if anything fails); returns the path."""

    return write_text(path, meshcat.StaticHtml())
