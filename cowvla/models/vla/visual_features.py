"""Continuous visual features beside the VQ ids: a convolutional stem, one vector per grid cell.

With ``visual_features="conv"`` every visual token of an *observed* image (each keyframe the
policy sees, and v1 in pre-training) gets, added to its id embedding, the feature of its cell
from a small strided CNN over the frame's pixels, as hybrid ViTs put a convolutional stem
under a transformer. The VQ id says which of 512 codes a cell looks like; the stem's feature,
trained by the decoder's own losses, carries the locality bias and the within-cell detail that
a small decoder cannot learn from ids alone on a CPU budget. Images the decoder *predicts* (vf
in pre-training) get no features, so their tokens are predicted from context as in the paper.
With ``visual_features="keypoints"`` the stem also reads two coordinate channels and turns a
mid-resolution map into spatial-softmax keypoints (Levine et al., 2016; the `pixel_bc`
reference policy's perception): each keypoint is an expected image position, and their
projection is added to every cell's feature of that image, so any visual token carries where
the arm and the objects are as numbers rather than as a pattern over 64 tokens to be learned.
With ``film`` the instruction also conditions the stem: the mean embedding of the prompt's text
tokens scales and shifts the stem's last feature map channel by channel (FiLM, Perez et al.,
2018), as in the `pixel_bc` reference policy, so a cell's feature can already say whether the
object the instruction names lies there, instead of the transformer learning that match by
attention from a few hundred demos.
The paper's decoder reads ids only; the ``paper`` preset keeps ``visual_features="none"``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from cowvla.models.keypoints import spatial_softmax


class ConvStem(nn.Module):
    """``(N, 3, H, W)`` in [-1, 1] → ``(N, g·g, out_dim)`` in the VQ grid's raster order.

    Parameters:
        image_size: ``H = W`` in pixels.
        grid: cells per side (``g``; the VQ grid, ``sqrt(tokens_per_image)``).
        width: channels after the first stride-2 convolution, doubled at each further one.
        out_dim: feature size (the decoder's width).
        groups: GroupNorm groups.
        keypoints: spatial-softmax keypoints read from the map one level above the grid
            (twice its resolution); 0 for none. With keypoints the input also gets two
            coordinate channels.
        film_dim: size of the conditioning vector that FiLMs the last map (0: no FiLM).
    """

    def __init__(self, image_size: int, grid: int, width: int, out_dim: int, groups: int = 8, keypoints: int = 0,
                 film_dim: int = 0):
        super().__init__()
        if grid < 1 or image_size % grid or not math.log2(image_size // grid).is_integer():
            raise ValueError(f"image_size={image_size} over a {grid}x{grid} grid: expected a power-of-two cell size")
        levels = int(math.log2(image_size // grid))
        if keypoints and levels < 2:
            raise ValueError(f"keypoints need at least two stride-2 levels, got image_size={image_size}, grid={grid}")
        layers: list[nn.Module] = []
        c_in = 3 + (2 if keypoints else 0)
        for i in range(levels):
            c_out = width * 2**i
            layers += [nn.Conv2d(c_in, c_out, 3, 2, 1), nn.GroupNorm(min(groups, c_out), c_out), nn.GELU(),
                       nn.Conv2d(c_out, c_out, 3, 1, 1), nn.GroupNorm(min(groups, c_out), c_out), nn.GELU()]
            c_in = c_out
        layers.append(nn.Conv2d(c_in, out_dim, 1))
        self.net = nn.Sequential(*layers)
        self.film = None
        if film_dim:
            self.film = nn.Linear(film_dim, 2 * c_in)
            nn.init.zeros_(self.film.weight)  # starts as the unconditioned stem
            nn.init.zeros_(self.film.bias)
        self.keypoints = None
        if keypoints:
            self._tap = 6 * (levels - 1)  # end of the level above the grid (six layers a level)
            self.keypoints = nn.Conv2d(width * 2 ** (levels - 2), keypoints, 1)
            self.keypoint_project = nn.Linear(2 * keypoints, out_dim)
            coords = torch.linspace(-1, 1, image_size)
            yy, xx = torch.meshgrid(coords, coords, indexing="ij")
            self.register_buffer("coords", torch.stack([xx, yy])[None], persistent=False)  # (1, 2, H, W)

    def forward(self, images: torch.Tensor, condition: torch.Tensor | None = None) -> torch.Tensor:
        """``condition (N, film_dim)``: one vector per image, needed with ``film_dim``."""
        if (self.film is None) != (condition is None):
            raise ValueError(f"ConvStem(film_dim={0 if self.film is None else self.film.in_features}) "
                             f"got condition={None if condition is None else tuple(condition.shape)}")
        x, points = images, None
        if self.keypoints is not None:
            x = torch.cat([images, self.coords.expand(len(images), -1, -1, -1).to(images.dtype)], dim=1)
            x = self.net[: self._tap](x)
            points = self.keypoint_project(spatial_softmax(self.keypoints(x)))  # (N, out_dim)
            x = self.net[self._tap : -1](x)
        else:
            x = self.net[:-1](x)
        if self.film is not None:
            gain, bias = self.film(condition).chunk(2, dim=-1)
            x = x * (1 + gain[..., None, None]) + bias[..., None, None]
        cells = self.net[-1](x).flatten(2).transpose(1, 2)  # (N, C, g, g) -> (N, g*g, C)
        return cells if points is None else cells + points.unsqueeze(1)
