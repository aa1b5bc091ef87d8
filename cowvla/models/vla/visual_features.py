"""Continuous visual features beside the VQ ids: a convolutional stem, one vector per grid cell.

With ``visual_features="conv"`` every visual token of an *observed* image (each keyframe the
policy sees, and v1 in pre-training) gets, added to its id embedding, the feature of its cell
from a small strided CNN over the frame's pixels, as hybrid ViTs put a convolutional stem
under a transformer. The VQ id says which of 512 codes a cell looks like; the stem's feature,
trained by the decoder's own losses, carries the locality bias and the within-cell detail that
a small decoder cannot learn from ids alone on a CPU budget. Images the decoder *predicts* (vf
in pre-training) get no features, so their tokens are predicted from context as in the paper.
The paper's decoder reads ids only; the ``paper`` preset keeps ``visual_features="none"``.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class ConvStem(nn.Module):
    """``(N, 3, H, W)`` in [-1, 1] → ``(N, g·g, out_dim)`` in the VQ grid's raster order.

    Parameters:
        image_size: ``H = W`` in pixels.
        grid: cells per side (``g``; the VQ grid, ``sqrt(tokens_per_image)``).
        width: channels after the first stride-2 convolution, doubled at each further one.
        out_dim: feature size (the decoder's width).
        groups: GroupNorm groups.
    """

    def __init__(self, image_size: int, grid: int, width: int, out_dim: int, groups: int = 8):
        super().__init__()
        if grid < 1 or image_size % grid or not math.log2(image_size // grid).is_integer():
            raise ValueError(f"image_size={image_size} over a {grid}x{grid} grid: expected a power-of-two cell size")
        layers: list[nn.Module] = []
        c_in = 3
        for i in range(int(math.log2(image_size // grid))):
            c_out = width * 2**i
            layers += [nn.Conv2d(c_in, c_out, 3, 2, 1), nn.GroupNorm(min(groups, c_out), c_out), nn.GELU(),
                       nn.Conv2d(c_out, c_out, 3, 1, 1), nn.GroupNorm(min(groups, c_out), c_out), nn.GELU()]
            c_in = c_out
        layers.append(nn.Conv2d(c_in, out_dim, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.net(images).flatten(2).transpose(1, 2)  # (N, C, g, g) -> (N, g*g, C)
