"""Shared fixtures for the VLA decoder tests: a small vocabulary and the `smoke` decoder."""

import pytest
import torch

from cowvla.models.vla import VLADecoder
from cowvla.tokenizers.vocab import VocabLayout
from tests.presets import vla_config


@pytest.fixture
def layout() -> VocabLayout:
    return VocabLayout(text_size=20, visual_size=40, action_size=30, latent_action_size=8)


@pytest.fixture
def model(layout) -> VLADecoder:
    torch.manual_seed(0)
    return VLADecoder(vla_config("smoke"), layout).eval()
