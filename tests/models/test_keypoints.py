"""Spatial-softmax keypoints (the `pixel_bc` reference policy's perception) are positions."""

from __future__ import annotations

import torch

from cowvla.models.keypoints import spatial_softmax


def test_spatial_softmax_finds_a_peak():
    """A sharp peak at column 6, row 1 of an 8 x 8 map comes out at its coordinates in [-1, 1]."""
    x = torch.full((1, 1, 8, 8), -50.0)
    x[0, 0, 1, 6] = 50.0
    xy = spatial_softmax(x)[0]
    grid = torch.linspace(-1, 1, 8)
    torch.testing.assert_close(xy, torch.stack([grid[6], grid[1]]))
