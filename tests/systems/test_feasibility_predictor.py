"""Tests of grop_drake.systems.feasibility_predictor.FeasibilityPredictor."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource
from pydrake.systems.sensors import ImageRgba8U

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import TopDownImageGeometry
from grop_drake.learning.checkpoint import save_checkpoint
from grop_drake.learning.config import ModelConfig
from grop_drake.learning.errors import CheckpointError
from grop_drake.learning.models import build_model
from grop_drake.systems.feasibility_predictor import FeasibilityPredictor
from tests.helpers import red_channel_heatmap, red_channel_model

CFG = ModelConfig(name="fcn_small", width=4)
GAIN, BIAS = 1.5, 0.25


def _model():
    torch.manual_seed(0)
    return build_model(CFG).eval()


def _image(seed: int = 0) -> ImageRgba8U:
    image = ImageRgba8U(64, 32)
    image.mutable_data[:] = np.random.default_rng(seed).integers(0, 256, (32, 64, 4),
                                                                 dtype=np.uint8)
    return image


def test_ports_output_and_caching():
    model = red_channel_model(GAIN, BIAS)
    system = FeasibilityPredictor(model)
    assert system.get_input_port(0).get_name() == "color_image"
    assert system.get_input_port(1).get_name() == "target"
    assert system.GetOutputPort("feasibility_map").get_name() == "feasibility_map"
    context = system.CreateDefaultContext()
    image = _image()
    system.GetInputPort("color_image").FixValue(context, image)
    system.GetInputPort("target").FixValue(context, [0.5, -0.2, 0.75])
    heatmap = system.GetOutputPort("feasibility_map").Eval(context)
    assert isinstance(heatmap, Heatmap)
    np.testing.assert_allclose(heatmap.target, [0.5, -0.2, 0.75])
    # The heatmap in closed form: sigmoid(gain * normalised red + bias) at every pixel.
    np.testing.assert_allclose(heatmap.values, red_channel_heatmap(image.data, GAIN, BIAS),
                               atol=1e-5)
    assert heatmap.values.std() > 0.05
    assert system.num_predictions == 1
    system.GetOutputPort("feasibility_map").Eval(context)
    # A new target re-centres without re-running the network.
    system.GetInputPort("target").FixValue(context, [1.0, 0.3, 0.75])
    moved = system.GetOutputPort("feasibility_map").Eval(context)
    np.testing.assert_allclose(moved.target, [1.0, 0.3, 0.75])
    np.testing.assert_array_equal(moved.values, heatmap.values)
    assert system.num_predictions == 1
    # CalcOutput gives the same value.
    output = system.AllocateOutput()
    system.CalcOutput(context, output)
    np.testing.assert_array_equal(output.get_data(0).get_value().values, moved.values)
    # A new image runs the network again.
    system.GetInputPort("color_image").FixValue(context, _image(1))
    again = system.GetOutputPort("feasibility_map").Eval(context)
    assert system.num_predictions == 2
    np.testing.assert_allclose(again.values, red_channel_heatmap(_image(1).data, GAIN, BIAS),
                               atol=1e-5)


def test_from_checkpoint_and_in_a_diagram(tmp_path):
    model = red_channel_model(GAIN, BIAS)
    geometry = TopDownImageGeometry()
    save_checkpoint(tmp_path / "m.pt", model, model.config, None, None, {},
                    image_geometry=geometry)
    builder = DiagramBuilder()
    system = builder.AddSystem(FeasibilityPredictor(tmp_path / "m.pt"))
    assert system.image_geometry == geometry
    image = builder.AddSystem(ConstantValueSource(AbstractValue.Make(_image())))
    target = builder.AddSystem(ConstantVectorSource([0.0, 0.4, 0.75]))
    builder.Connect(image.get_output_port(), system.GetInputPort("color_image"))
    builder.Connect(target.get_output_port(), system.GetInputPort("target"))
    builder.ExportOutput(system.GetOutputPort("feasibility_map"), "feasibility_map")
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)
    heatmap = diagram.GetOutputPort("feasibility_map").Eval(simulator.get_context())
    direct = FeasibilityPredictor(model)
    ctx = direct.CreateDefaultContext()
    direct.GetInputPort("color_image").FixValue(ctx, _image())
    direct.GetInputPort("target").FixValue(ctx, [0.0, 0.4, 0.75])
    np.testing.assert_allclose(heatmap.values,
                               direct.GetOutputPort("feasibility_map").Eval(ctx).values,
                               atol=1e-6)
    np.testing.assert_allclose(heatmap.values, red_channel_heatmap(_image().data, GAIN, BIAS),
                               atol=1e-5)
    assert heatmap.fea_m(np.array([0.0, 0.4])) == pytest.approx(
        float(heatmap.values[15:17, 31:33].mean()), abs=1e-9)


def test_a_checkpoint_is_checked_against_the_camera_at_construction(tmp_path):
    """A checkpoint path with a geometry other than the one it was trained on is refused when
    the system is built, not at its first evaluation."""
    model = _model()
    save_checkpoint(tmp_path / "m.pt", model, model.config, None, None, {},
                    image_geometry=TopDownImageGeometry(width=64, height=32))
    FeasibilityPredictor(tmp_path / "m.pt", TopDownImageGeometry(width=64, height=32))
    with pytest.raises(CheckpointError, match="trained on images"):
        FeasibilityPredictor(tmp_path / "m.pt",
                             TopDownImageGeometry(width=64, height=32, meters_per_pixel=0.03))


def test_errors():
    model = _model()
    with pytest.raises(CheckpointError, match="^image_geometry: 32x32 .*input size 64x32"):
        FeasibilityPredictor(model, TopDownImageGeometry(width=32, height=32))
    system = FeasibilityPredictor(model)
    context = system.CreateDefaultContext()
    system.GetInputPort("color_image").FixValue(context, ImageRgba8U(32, 32))
    system.GetInputPort("target").FixValue(context, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="expected 64x32"):
        system.GetOutputPort("feasibility_map").Eval(context)
    context = system.CreateDefaultContext()
    system.GetInputPort("color_image").FixValue(context, _image())
    with pytest.raises(RuntimeError, match="target"):
        system.GetOutputPort("feasibility_map").Eval(context)
