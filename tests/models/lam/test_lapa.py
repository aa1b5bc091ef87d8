"""LAPA-specific behaviour: paper defaults and which frames of a clip form the pair."""

from __future__ import annotations

import torch

from cowvla.models.lam import FRAMES, LAPA, LAPAConfig


def test_defaults_follow_lapa():
    c = LAPAConfig()
    assert (c.n_tokens, c.codebook_size) == (4, 8)


def test_training_losses_pair_first_and_last_frame(clips):
    torch.manual_seed(0)
    model = LAPA(LAPAConfig(width=32, heads=2, encoder_depth=1, decoder_depth=1)).eval()
    with torch.no_grad():
        base, _ = model.training_losses({FRAMES: clips}, step=0)
        middle = clips.clone()
        middle[:, 1:-1] = torch.rand_like(middle[:, 1:-1])
        same, _ = model.training_losses({FRAMES: middle}, step=0)
        last = clips.clone()
        last[:, -1] = torch.rand_like(last[:, -1])
        moved, _ = model.training_losses({FRAMES: last}, step=0)
    torch.testing.assert_close(same, base)
    assert not torch.allclose(moved, base)
