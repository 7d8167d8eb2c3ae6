"""A Drake system wrapping the feasibility network Psi: RGB image + target -> Heatmap (Eq. 3).

Ports:

* input ``color_image``: abstract ``ImageRgba8U`` of the image geometry's size (what
  ``RgbdSensor.color_image_output_port()`` provides), the top-down image IM^y centred above
  the target;
* input ``target``: vector (3,), the world target y the image is centred on;
* output ``feasibility_map``: abstract :class:`grop_drake.feasibility.heatmap.Heatmap` (dense, in
  [0, 1]).

The network runs in a cache entry that depends on ``color_image`` only, so it is evaluated once
per distinct image (Drake's caching); changing only ``target`` re-centres the Heatmap without
re-running the network.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer
from pydrake.systems.sensors import ImageRgba8U

from grop_drake.feasibility.heatmap import Heatmap
from grop_drake.feasibility.image_geometry import TopDownImageGeometry
from grop_drake.learning.checkpoint import CheckpointRef
from grop_drake.learning.errors import CheckpointError
from grop_drake.learning.models import FeasibilityNet

__all__ = ["FeasibilityPredictor"]


class FeasibilityPredictor(LeafSystem):
    """Runs Psi on the ``color_image`` input and outputs the Heatmap around ``target``."""

    def __init__(self, model: FeasibilityNet | CheckpointRef | str | Path,
                 image_geometry: TopDownImageGeometry | None = None) -> None:
        """Constructs the system.

        Args:
            model: A FeasibilityNet (put in eval mode), a CheckpointRef or a checkpoint path.
            image_geometry: The geometry of the input images; defaults to the checkpoint's
                recorded geometry, else to the model's input size at the default resolution.

        Raises:
            CheckpointError: the image geometry does not match the checkpoint's recorded
                geometry, or its size does not match the model's input size (named as the
                ``image_geometry`` argument).
        """
        super().__init__()
        if isinstance(model, CheckpointRef | str | Path):
            model, meta = CheckpointRef.resolve(model).load(image_geometry)
            if image_geometry is None:
                image_geometry = meta.get("image_geometry")
        cfg = model.config
        if image_geometry is None:
            image_geometry = TopDownImageGeometry(width=cfg.input_width, height=cfg.input_height)
        if (image_geometry.height, image_geometry.width) != (cfg.input_height, cfg.input_width):
            raise CheckpointError(
                f"image_geometry: {image_geometry.width}x{image_geometry.height} (WxH) is not "
                f"the model's input size {cfg.input_width}x{cfg.input_height}")
        self._model = model.eval()
        self._geometry = image_geometry
        self.num_predictions = 0  # the number of network evaluations, for tests/diagnostics
        w, h = image_geometry.width, image_geometry.height
        self._image_port = self.DeclareAbstractInputPort(
            "color_image", AbstractValue.Make(ImageRgba8U(w, h)))
        self._target_port = self.DeclareVectorInputPort("target", 3)
        self._dense_cache = self.DeclareCacheEntry(
            "dense feasibility prediction",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros((h, w))),
                          calc=self._CalcDense),
            {self.input_port_ticket(self._image_port.get_index())})
        self.DeclareAbstractOutputPort(
            "feasibility_map",
            lambda: AbstractValue.Make(Heatmap.uniform(0.0, image_geometry, np.zeros(3))),
            self._CalcHeatmap,
            {self._dense_cache.ticket(),
             self.input_port_ticket(self._target_port.get_index())})

    @property
    def image_geometry(self) -> TopDownImageGeometry:
        """The geometry of the input images."""
        return self._geometry

    @property
    def model(self) -> FeasibilityNet:
        """The wrapped network."""
        return self._model

    def _CalcDense(self, context, value: AbstractValue) -> None:
        if not self._image_port.HasValue(context):
            raise RuntimeError("FeasibilityPredictor: input port 'color_image' is not connected")
        image = self._image_port.Eval(context)
        data = np.asarray(image.data)
        g = self._geometry
        if data.shape[:2] != (g.height, g.width):
            raise ValueError(f"FeasibilityPredictor: color_image is {data.shape[1]}x{data.shape[0]}"
                             f" (WxH), expected {g.width}x{g.height}")
        with torch.inference_mode():
            p = self._model.predict(data[None, ..., :3])
        self.num_predictions += 1
        value.set_value(p[0, 0].numpy().astype(float))

    def _CalcHeatmap(self, context, output: AbstractValue) -> None:
        if not self._target_port.HasValue(context):
            raise RuntimeError("FeasibilityPredictor: input port 'target' is not connected")
        dense = self._dense_cache.Eval(context)
        target = self._target_port.Eval(context)
        output.set_value(Heatmap(dense, self._geometry, np.asarray(target, dtype=float)))
