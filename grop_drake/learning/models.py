"""Fully convolutional feasibility networks Psi: IM^y (uint8 RGB) -> dense logits of h^y.

Every model takes raw images, channels last, ``(B, H, W, C)`` with ``C`` 3 or 4 (an alpha
channel, e.g. from ``ImageRgba8U``, is dropped), ``uint8`` or float in [0, 255]; it normalises
them itself (``(x / 255 - 0.5) / 0.25``) and, with ``ModelConfig.coord_channels``, appends two
constant CoordConv channels holding the pixel-centre coordinates normalised to [-1, 1]
(``u`` then ``v``). ``forward`` returns dense logits ``(B, 1, H, W)``; :meth:`predict` returns
their sigmoid, the heatmap in [0, 1].

Registry (:data:`MODELS`, :func:`build_model`):

* ``fcn_small`` (default): a compact encoder-decoder for CPU: a full-resolution stem, two
  stride-2 stages (H/2, H/4), FCN-style additive skip fusion on the way up (1x1 projection,
  bilinear upsampling, add the skip, 3x3 conv), a 1x1 scoring head. ~84k parameters at width
  16, receptive field 27 px (1.7 m at 6.25 cm/px).
* ``fcn_vgg16``: FCN-8s on the VGG16 conv blocks (2-2-3-3-3 convs of 64-128-256-512-512 x
  ``width/64``, each block followed by 2x2 max pooling), conv6/conv7 as convolutions with
  ``fc_channels`` channels and dropout, score layers, and FCN-8s fusion: 2x transposed conv of
  the stride-32 scores + scores of pool4, 2x transposed conv + scores of pool3, 8x transposed
  conv (``upscore_final``) to the input size (transposed convs initialised to bilinear
  interpolation, score layers of the skips zero-initialised, as in FCN). Adaptation to the 64x32
  input: all convs use "same" padding instead of FCN's 100-px pad and crop layers, so sizes stay
  exact; the number of pooling stages is ``n = min(5, floor(log2(min(H, W))))`` so that the
  coarsest map is at least 1 px (for 32x64 all five pools stay and pool5 is 1x2; for smaller
  inputs the last ``5 - n`` blocks run unpooled, DeepLab-style); the skips are taken from the
  last two pooled stages before the coarsest. conv6 is 3x3 instead of 7x7: on the 1x2 pool5 map
  a 3x3 kernel already sees the whole map, and it needs 5.4x fewer weights. Trained from scratch
  (no ImageNet weights can be fetched here).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from grop_drake.learning.config import ModelConfig

__all__ = ["MODELS", "FcnSmall", "FcnVgg16", "FeasibilityNet", "build_model",
           "count_parameters", "images_to_tensor"]

_MEAN = 0.5
_STD = 0.25


def images_to_tensor(images: np.ndarray | torch.Tensor) -> torch.Tensor:
    """Raw ``(H, W, C)`` or ``(B, H, W, C)`` images (numpy or torch) as a batched tensor."""
    t = torch.as_tensor(np.ascontiguousarray(images)) if isinstance(images, np.ndarray) \
        else images
    if t.ndim == 3:
        t = t.unsqueeze(0)
    if t.ndim != 4 or t.shape[-1] not in (3, 4):
        raise ValueError(f"images must be (B, H, W, 3|4) channels-last, got {tuple(t.shape)}")
    return t


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    if kind == "group":
        return nn.GroupNorm(math.gcd(4, channels), channels)
    return nn.Identity()


def _conv(cin: int, cout: int, norm: str, *, kernel: int = 3, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride=stride, padding=kernel // 2, bias=norm == "none"),
        _norm(norm, cout), nn.ReLU(inplace=True))


def _bilinear_kernel(channels: int, kernel: int) -> torch.Tensor:
    """Weights of a per-channel transposed conv that upsamples bilinearly."""
    factor = (kernel + 1) // 2
    center = factor - 1 if kernel % 2 == 1 else factor - 0.5
    og = np.ogrid[:kernel, :kernel]
    filt = (1 - abs(og[0] - center) / factor) * (1 - abs(og[1] - center) / factor)
    w = np.zeros((channels, channels, kernel, kernel), dtype=np.float32)
    for i in range(channels):
        w[i, i] = filt
    return torch.from_numpy(w)


class FeasibilityNet(nn.Module):
    """Base class: input normalisation, CoordConv channels, ``predict``."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        self.config = config
        self.in_channels = 3 + (2 if config.coord_channels else 0)

    def preprocess(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, H, W, C)`` raw images -> ``(B, 3 [+2], H, W)`` normalised float input."""
        images = images_to_tensor(images)
        x = images[..., :3].permute(0, 3, 1, 2).to(torch.float32)
        x = (x * (1.0 / 255.0) - _MEAN) * (1.0 / _STD)
        if self.config.coord_channels:
            b, _, h, w = x.shape
            v = (torch.arange(h, dtype=torch.float32) + 0.5) * (2.0 / h) - 1.0
            u = (torch.arange(w, dtype=torch.float32) + 0.5) * (2.0 / w) - 1.0
            grid = torch.stack([u.expand(h, w), v[:, None].expand(h, w)], 0)
            x = torch.cat([x, grid.expand(b, 2, h, w)], 1)
        return x

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Dense logits ``(B, 1, H, W)`` of raw images ``(B, H, W, C)``."""
        return self.forward_features(self.preprocess(images))

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:  # pragma: no cover
        """Logits of the preprocessed input."""
        raise NotImplementedError

    @torch.no_grad()
    def predict(self, images: np.ndarray | torch.Tensor,
                num_threads: int | None = 1) -> torch.Tensor:
        """The heatmaps ``sigmoid(logits)`` in [0, 1], ``(B, 1, H, W)`` (no grad, eval mode).

        Args:
            images: Raw channels-last images.
            num_threads: torch intra-op threads for this call (None: leave as is). One thread
                is fastest for these small images, and two threads on a busy 2-core machine
                were measured 100x slower; the caller's setting is restored.

        The module's train/eval mode is restored afterwards.
        """
        was_training = self.training
        threads = torch.get_num_threads()
        if num_threads is not None:
            torch.set_num_threads(int(num_threads))
        self.eval()
        try:
            with torch.inference_mode():
                return torch.sigmoid(self(images_to_tensor(images)))
        finally:
            self.train(was_training)
            torch.set_num_threads(threads)


class FcnSmall(FeasibilityNet):
    """Compact FCN for CPU (see the module docstring)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__(config)
        w, n = config.width, config.norm
        self.stem = _conv(self.in_channels, w, n)
        self.down1 = nn.Sequential(_conv(w, 2 * w, n, stride=2), _conv(2 * w, 2 * w, n))
        self.down2 = nn.Sequential(_conv(2 * w, 4 * w, n, stride=2), _conv(4 * w, 4 * w, n))
        self.proj2 = nn.Conv2d(4 * w, 2 * w, 1)
        self.fuse2 = _conv(2 * w, 2 * w, n)
        self.proj1 = nn.Conv2d(2 * w, w, 1)
        self.fuse1 = _conv(w, w, n)
        self.head = nn.Conv2d(w, 1, 1)

    @staticmethod
    def _up(x: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        return F.interpolate(x, size=like.shape[-2:], mode="bilinear", align_corners=False)

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:
        """Logits of the preprocessed input."""
        s0 = self.stem(x)
        s1 = self.down1(s0)
        s2 = self.down2(s1)
        y = self.fuse2(self._up(self.proj2(s2), s1) + s1)
        y = self.fuse1(self._up(self.proj1(y), s0) + s0)
        return self.head(y)


class FcnVgg16(FeasibilityNet):
    """FCN-8s on VGG16, adapted to small inputs (see the module docstring)."""

    _BLOCKS = ((1, 2), (2, 2), (4, 3), (8, 3), (8, 3))  # (channel multiple, convs)

    def __init__(self, config: ModelConfig) -> None:
        super().__init__(config)
        w, n = config.width, config.norm
        self.num_pools = min(5, int(math.floor(math.log2(min(config.input_height,
                                                              config.input_width)))))
        if self.num_pools < 3:
            raise ValueError(f"fcn_vgg16 needs inputs of at least 8x8 px, got "
                             f"{config.input_height}x{config.input_width}")
        blocks, cin = [], self.in_channels
        for i, (mult, reps) in enumerate(self._BLOCKS):
            layers: list[nn.Module] = []
            for _ in range(reps):
                layers.append(_conv(cin, mult * w, n))
                cin = mult * w
            if i < self.num_pools:
                layers.append(nn.MaxPool2d(2, 2, ceil_mode=True))
            blocks.append(nn.Sequential(*layers))
        self.blocks = nn.ModuleList(blocks)
        # The skip features: outputs of pooled stages num_pools-2 and num_pools-1 (1-based),
        # i.e. pool3 and pool4 for five pools.
        self.skip_a = self.num_pools - 3  # 0-based block index of "pool3"
        self.skip_b = self.num_pools - 2  # "pool4"
        ca = self._BLOCKS[self.skip_a][0] * w
        cb = self._BLOCKS[self.skip_b][0] * w
        fc, p = config.fc_channels, config.dropout
        self.fc6 = nn.Sequential(nn.Conv2d(cin, fc, 3, padding=1), nn.ReLU(inplace=True),
                                 nn.Dropout2d(p))
        self.fc7 = nn.Sequential(nn.Conv2d(fc, fc, 1), nn.ReLU(inplace=True), nn.Dropout2d(p))
        self.score_fr = nn.Conv2d(fc, 1, 1)
        self.score_pool4 = nn.Conv2d(cb, 1, 1)
        self.score_pool3 = nn.Conv2d(ca, 1, 1)
        self.upscore2 = nn.ConvTranspose2d(1, 1, 4, stride=2, padding=1, bias=False)
        self.upscore_pool4 = nn.ConvTranspose2d(1, 1, 4, stride=2, padding=1, bias=False)
        f = 2 ** self.skip_b  # stride of "pool3": 8 for five pools (FCN-8s' upscore8)
        self.upscore_final = nn.ConvTranspose2d(1, 1, 2 * f, stride=f, padding=f // 2,
                                                bias=False)
        self._init_weights()

    def _init_weights(self) -> None:
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
                if m.bias is not None:
                    nn.init.zeros_(m.bias)
        for m in (self.score_pool4, self.score_pool3):
            nn.init.zeros_(m.weight)
            nn.init.zeros_(m.bias)
        nn.init.normal_(self.score_fr.weight, std=1e-3)
        nn.init.zeros_(self.score_fr.bias)
        with torch.no_grad():
            for up in (self.upscore2, self.upscore_pool4, self.upscore_final):
                up.weight.copy_(_bilinear_kernel(1, up.kernel_size[0]))

    @staticmethod
    def _fit(x: torch.Tensor, size: torch.Size) -> torch.Tensor:
        if x.shape[-2:] == size:
            return x
        return F.interpolate(x, size=size, mode="bilinear", align_corners=False)

    def forward_features(self, x: torch.Tensor) -> torch.Tensor:
        """Logits of the preprocessed input."""
        size = x.shape[-2:]
        feats = []
        for block in self.blocks:
            x = block(x)
            feats.append(x)
        pool3, pool4 = feats[self.skip_a], feats[self.skip_b]
        y = self.score_fr(self.fc7(self.fc6(x)))
        y = self._fit(self.upscore2(y), pool4.shape[-2:]) + self.score_pool4(pool4)
        y = self._fit(self.upscore_pool4(y), pool3.shape[-2:]) + self.score_pool3(pool3)
        return self._fit(self.upscore_final(y), size)


#: Registered models by name.
MODELS: dict[str, type[FeasibilityNet]] = {"fcn_small": FcnSmall, "fcn_vgg16": FcnVgg16}


def build_model(config: ModelConfig) -> FeasibilityNet:
    """Instantiates the registered model ``config.name`` (initialised from torch's RNG).

    Raises:
        KeyError: If the name is not registered (the message lists the known names).
    """
    try:
        cls = MODELS[config.name]
    except KeyError:
        raise KeyError(f"unknown model {config.name!r}; known: {sorted(MODELS)}") from None
    return cls(config)


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
