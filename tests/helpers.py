"""Helpers shared by the tests and by ``python -m tools.golden``: the tiny checkpoint, the tiny
studies' command lines, and networks whose output is known in closed form.

Nothing here is a test; pytest collects only ``test_*.py``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The tiny studies' world spelled out on the command line (the pre-calibration world, as the
#: shipped ``banquet_original`` entry), so that a change of the default scenario does not move
#: the pinned numbers of the tiny studies (tests/golden/).
SCENARIO_TEXT = ("{targets: {placement: uniform}, "
                 "noise: {kind: gaussian, sigma_xy: 0.10, sigma_theta: 0.10}, "
                 "baselines: {reach_radius: 1.05}}")


def make_tiny_checkpoint(folder: Path, dataset_sha256: str | None = None) -> Path:
    """A real (tiny, 1-epoch) FCN trained on the synthetic dataset, saved under ``folder``.

    Deterministic: the same weights on every call on one machine (no mocked network).
    """
    from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry
    from grop_drake.learning.checkpoint import save_checkpoint
    from grop_drake.learning.config import ModelConfig, TrainConfig
    from grop_drake.learning.synthetic import SyntheticConfig, make_synthetic_dataset
    from grop_drake.learning.train import train

    folder = Path(folder)
    data = make_synthetic_dataset(folder / "data", SyntheticConfig(num_envs=3, tasks_per_env=2))
    run = train(data, None, ModelConfig(width=4), TrainConfig(epochs=1, batch_size=4),
                progress=False)
    return save_checkpoint(folder / "fcn.pt", run.model, run.model_config, None,
                           dataset_sha256, {}, image_geometry=TopDownImageGeometry(),
                           label_grid=LabelGrid())


#: The golden studies' network (:func:`make_closed_form_checkpoint`): gain and bias of
#: ``sigmoid(gain * r + bias)`` over the normalised red channel r (h from about 0.13 to 0.94
#: on the rendered images).
CLOSED_FORM_NET = (1.5, 0.5)


def make_closed_form_checkpoint(folder: Path) -> Path:
    """:func:`red_channel_model` with :data:`CLOSED_FORM_NET`, saved as a real checkpoint.

    The golden studies use it instead of a trained network: every weight is 0 or a hand-set
    value, so each convolution sums one product and zeros, exactly, on every CPU. A trained
    network's sums are ordered by the CPU's vector width (AVX2 vs AVX-512 kernels), its
    heatmaps move in the 7th digit, and the tiny studies' nearly tied plans (a 1-epoch net's
    heatmaps are nearly flat) then rank differently: the same checkpoint gave another DVH
    plan on another CPU.
    """
    from grop_drake.feasibility.image_geometry import LabelGrid, TopDownImageGeometry
    from grop_drake.learning.checkpoint import save_checkpoint
    from grop_drake.learning.config import ModelConfig

    gain, bias = CLOSED_FORM_NET
    return save_checkpoint(Path(folder) / "closed_form.pt", red_channel_model(gain, bias),
                           ModelConfig(name="fcn_small", width=4, norm="none"), None, None, {},
                           image_geometry=TopDownImageGeometry(), label_grid=LabelGrid())


def weights_digest(checkpoint: Path) -> str:
    """sha256 over a checkpoint's tensors (names, shapes, bytes): what the numbers depend
    on, unlike the file's bytes."""
    from grop_drake.learning.checkpoint import load_checkpoint

    model, _ = load_checkpoint(checkpoint)
    h = hashlib.sha256()
    for name, tensor in sorted(model.state_dict().items()):
        t = tensor.detach().cpu().contiguous()
        h.update(name.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.numpy().tobytes())
    return h.hexdigest()


# ------------------------------------------------------------------- the tiny studies' argv
#: The methods of the golden Fig. 3 (Fig. 3's defaults before the no-learning rivals joined
#: them, issue 20; the rivals have their own tests).
FIG3_GOLDEN_METHODS = "grop,grop_sharp,satisficing,petlon,dvh,fcn_planning,grop_replan,grop_oracle"


def fig3_argv(out: Path, checkpoint: Path, *extra: str) -> list[str]:
    """Fig. 3 on 3 tasks (one per difficulty group) with 1 ground-truth trial per cell."""
    methods = [] if "--methods" in extra else ["--methods", FIG3_GOLDEN_METHODS]
    return ["--out", str(out), "--num_tasks", "3", "--num_envs", "2", "--trials", "1",
            "--chunk", "1", "--checkpoint", str(checkpoint), "--executor", "serial",
            "--quiet", "--scenario_text", SCENARIO_TEXT, *methods, *extra]


def table1_argv(out: Path, checkpoint: Path, *extra: str) -> list[str]:
    """Table I on 2 tasks of evaluation environment 0, at the paper's three velocities (the
    methods pinned: the no-learning rivals, issue 20, joined the default list after the golden
    file)."""
    methods = [] if "--methods" in extra else ["--methods", "grop,grop_sharp,petlon,dvh"]
    return ["--out", str(out), "--num_tasks", "2", "--checkpoint", str(checkpoint),
            "--executor", "serial", "--quiet", "--scenario_text", SCENARIO_TEXT, *methods,
            *extra]


def tradeoff_argv(out: Path, checkpoint: Path, *extra: str) -> list[str]:
    """The R sweep on 2 tasks of one environment, R in {10, 80}, v = 0.4 m/s (the variants
    pinned: grop_refined, issue 20, joined the default list after the golden file)."""
    variants = [] if "--variants" in extra else ["--variants", "grop,grop_sharp"]
    return ["--out", str(out), "--num_tasks", "2", "--num_envs", "1", "--R", "10,80",
            "--velocities", "0.4", "--checkpoint", str(checkpoint), "--executor", "serial",
            "--quiet", "--scenario_text", SCENARIO_TEXT, *variants, *extra]


# ------------------------------------------------------------ networks known in closed form
def red_channel_model(gain: float, bias: float, width: int = 4):
    """An ``fcn_small`` whose heatmap is ``sigmoid(gain * r + bias)`` at every pixel, where
    ``r = (R / 255 - 0.5) / 0.25`` is the normalised red channel of *that* pixel.

    Built by hand (no batch norm): the stem passes ``r + 2`` (>= 0, so its ReLU is the
    identity) into channel 0, the coarse branch's projection into the full-resolution fusion
    is zero, the fusion passes channel 0 through, and the 1x1 head scores it with ``gain`` and
    bias ``bias - 2 gain``. Every other weight is zero.
    """
    import torch

    from grop_drake.learning.config import ModelConfig
    from grop_drake.learning.models import build_model

    model = build_model(ModelConfig(name="fcn_small", width=width, norm="none"))
    with torch.no_grad():
        for p in model.parameters():
            p.zero_()
        stem = model.stem[0]
        stem.weight[0, 0, 1, 1] = 1.0  # 3x3 kernel, centre tap, red channel
        stem.bias[0] = 2.0
        fuse = model.fuse1[0]
        fuse.weight[0, 0, 1, 1] = 1.0
        model.head.weight[0, 0, 0, 0] = float(gain)
        model.head.bias[0] = float(bias) - 2.0 * float(gain)
    return model.eval()


def red_channel_heatmap(image, gain: float, bias: float):
    """The closed form of :func:`red_channel_model`'s heatmap for a raw (H, W, 3|4) image."""
    import numpy as np

    r = (np.asarray(image, dtype=float)[..., 0] / 255.0 - 0.5) / 0.25
    return 1.0 / (1.0 + np.exp(-(gain * r + bias)))
