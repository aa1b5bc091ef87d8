"""Tiny synthetic video for the LME tests: coloured squares moving on black, (B, 3, T, H, W)."""

from __future__ import annotations

from typing import Callable

import pytest
import torch

from cowvla.models.lme import LatentMotionExtractor
from tests.presets import lme_config


def moving_square_clips(batch: int, frames: int, size: int = 32, side: int = 8, seed: int = 0) -> torch.Tensor:
    """(batch, 3, frames, size, size) clips in [-1, 1]; each square moves at a constant random velocity."""
    g = torch.Generator().manual_seed(seed)
    clips = -torch.ones(batch, 3, frames, size, size)
    span = frames - 1
    vmax = min(2, (size - side) // max(span, 1))
    for b in range(batch):
        colour = torch.rand(3, 1, 1, generator=g) * 1.5 - 0.5
        vy, vx = torch.randint(-vmax, vmax + 1, (2,), generator=g).tolist()
        # start far enough from the borders that the square stays inside for the whole clip
        y0 = torch.randint(max(0, -vy * span), size - side - max(0, vy * span) + 1, (1,), generator=g).item()
        x0 = torch.randint(max(0, -vx * span), size - side - max(0, vx * span) + 1, (1,), generator=g).item()
        for t in range(frames):
            y, x = y0 + vy * t, x0 + vx * t
            clips[b, :, t, y : y + side, x : x + side] = colour
    return clips


@pytest.fixture
def make_clips() -> Callable[..., torch.Tensor]:
    """The clip generator itself, for tests that need other lengths or batch sizes."""
    return moving_square_clips


@pytest.fixture
def smoke_model() -> LatentMotionExtractor:
    torch.manual_seed(0)
    return LatentMotionExtractor(lme_config("smoke")).eval()


@pytest.fixture
def smoke_clips() -> torch.Tensor:
    """Four 4-frame 32 px clips matching the smoke preset, (4, 3, 4, 32, 32)."""
    return moving_square_clips(batch=4, frames=4)
