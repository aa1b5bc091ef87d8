"""Spatial-softmax keypoints (Levine et al., 2016): a feature map's channels as image positions.

Each channel's softmax over the map is a distribution over where that channel fires; its mean
``(x, y)`` is a position a policy can act on, which global pooling would throw away. Used by
the `pixel_bc` reference policy and by the decoder's ``visual_features="keypoints"`` stem.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def spatial_softmax(x: torch.Tensor) -> torch.Tensor:
    """``(B, C, H, W)`` → ``(B, 2C)``: per channel, the softmax-weighted mean ``x`` then ``y`` in [-1, 1]."""
    B, C, H, W = x.shape
    p = F.softmax(x.flatten(2), dim=-1).view(B, C, H, W)
    xs = torch.linspace(-1, 1, W, device=x.device, dtype=x.dtype)
    ys = torch.linspace(-1, 1, H, device=x.device, dtype=x.dtype)
    return torch.cat([(p.sum(2) * xs).sum(-1), (p.sum(3) * ys).sum(-1)], dim=1)
