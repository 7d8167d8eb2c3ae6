"""The ceiling camera that renders IM^y: a Drake RgbdSensor with RenderEngineVtk.

The camera looks straight down from ``CameraParams.height_above_floor`` metres above the
target. Its frame C has x_C = +y_W (image columns run across the table), y_C = +x_W (rows run
along it) and z_C = -z_W (looking down), which is right-handed. Intrinsics are chosen so
that one pixel covers ``meters_per_pixel`` on the floor plane; see
:mod:`grop_drake.feasibility.image_geometry` for the pixel <-> world maps that this realises.

The intrinsics are a Drake :class:`~pydrake.systems.sensors.CameraConfig`
(:func:`MakeTopDownCameraConfig`) turned into render cameras by ``CameraConfig.MakeCameras``.
We do not call ``ApplyCameraConfig``: it also adds LCM image publishers (a ``DrakeLcm`` on
the default bus), which a planner's camera does not need; the sensor is added directly.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import (
    ColorRenderCamera,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderEngineVtkParams,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.sensors import CameraConfig, RgbdSensor

from grop_drake.feasibility.image_geometry import TopDownImageGeometry
from grop_drake.world.scenario import CameraParams
from grop_drake.world.tables import AddWorld

RENDERER_NAME = "grop_vtk"

#: R_WC: camera x along world +y, camera y along world +x, camera z down.
R_WC = RotationMatrix(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]))


def AddTopDownRenderer(scene_graph) -> None:
    """Registers the VTK renderer used by the top-down camera (idempotent)."""
    if not scene_graph.HasRenderer(RENDERER_NAME):
        params = RenderEngineVtkParams()
        params.default_clear_color = [0.55, 0.55, 0.55]
        scene_graph.AddRenderer(RENDERER_NAME, MakeRenderEngineVtk(params))


def MakeTopDownCameraConfig(params: CameraParams, name: str = "top_down_camera"
                            ) -> CameraConfig:
    """The Drake CameraConfig of the top-down camera: floor-plane resolution
    ``params.meters_per_pixel``, principal point at the image centre."""
    h = params.height_above_floor
    fov_y = 2.0 * math.atan(0.5 * params.height * params.meters_per_pixel / h)
    focal = 0.5 * params.height / math.tan(0.5 * fov_y)
    config = CameraConfig()
    config.name = name
    config.width, config.height = int(params.width), int(params.height)
    config.focal = CameraConfig.FocalLength(x=focal, y=focal)
    # Principal point at (W/2, H/2) in Drake's integer-pixel-centre coordinates: measured with
    # RenderEngineVtk, this puts the optical axis on the image centre in the continuous
    # convention of image_geometry (pixel i spans [i, i+1)); Drake's default (W/2 - 0.5)
    # renders half a pixel off (tests/world/test_camera.py).
    config.center_x, config.center_y = 0.5 * params.width, 0.5 * params.height
    config.clipping_near, config.clipping_far = h - 3.0, h + 1.0
    config.z_near, config.z_far = h - 2.9, h + 0.9
    config.renderer_name = RENDERER_NAME
    config.depth = True
    return config


def MakeTopDownCameras(params: CameraParams) -> tuple[ColorRenderCamera, DepthRenderCamera]:
    """Colour and depth cameras with floor-plane resolution ``params.meters_per_pixel``."""
    return MakeTopDownCameraConfig(params).MakeCameras()


def X_WCamera(target: np.ndarray, params: CameraParams) -> RigidTransform:
    """Pose of the camera that is centred above ``target`` (only x, y are used)."""
    t = np.asarray(target, dtype=float)
    return RigidTransform(R_WC, [t[0], t[1], params.height_above_floor])


def AddTopDownCamera(builder, scene_graph, params: CameraParams, name: str = "top_down_camera"):
    """Adds an RgbdSensor fixed to the world, initially above the origin.

    Move it per context with ``sensor.SetX_PB(sensor_context, X_WCamera(target, params))``.
    """
    AddTopDownRenderer(scene_graph)
    color, depth = MakeTopDownCameras(params)
    sensor = builder.AddNamedSystem(name, RgbdSensor(
        scene_graph.world_frame_id(), X_WCamera(np.zeros(3), params), color, depth))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


class TopDownRenderer:
    """Renders IM^y for any target of one environment (obstacles only, no robot).

    Owns a small diagram (plant + SceneGraph + RgbdSensor) built from the scenario and the
    environment; each :meth:`Render` moves the camera (a sensor parameter) and evaluates the
    colour port. Build once per environment and reuse.
    """

    def __init__(self, scenario, environment):
        from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
        from pydrake.systems.framework import DiagramBuilder


        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        AddWorld(plant, scenario, environment)
        plant.Finalize()
        self._params = scenario.camera
        self._sensor = AddTopDownCamera(builder, scene_graph, self._params)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._sensor_context = self._sensor.GetMyContextFromRoot(self._context)
        self.geometry = TopDownImageGeometry(self._params.width, self._params.height,
                                             self._params.meters_per_pixel)

    def render(self, target: np.ndarray) -> np.ndarray:
        """The (height, width, 3) uint8 RGB image centred above ``target``."""
        t = np.asarray(target, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError(f"camera target has NaN/inf: {t}")
        self._sensor.SetX_PB(self._sensor_context, X_WCamera(t, self._params))
        image = self._sensor.color_image_output_port().Eval(self._sensor_context)
        return np.array(image.data[:, :, :3], dtype=np.uint8, copy=True)
