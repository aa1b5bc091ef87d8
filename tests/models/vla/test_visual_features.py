"""The decoder's convolutional stem with spatial-softmax keypoints: keypoints are positions,
and the decoder's visual tokens read the frame's pixels through them."""

from __future__ import annotations

import torch

from cowvla.models.vla import VLADecoder
from cowvla.models.keypoints import spatial_softmax
from tests.presets import vla_config


def test_spatial_softmax_finds_a_peak():
    """A sharp peak at column 6, row 1 of an 8 x 8 map comes out at its coordinates in [-1, 1]."""
    x = torch.full((1, 1, 8, 8), -50.0)
    x[0, 0, 1, 6] = 50.0
    xy = spatial_softmax(x)[0]
    grid = torch.linspace(-1, 1, 8)
    torch.testing.assert_close(xy, torch.stack([grid[6], grid[1]]))


def test_decoder_with_keypoint_features_uses_the_pixels(layout, tmp_path):
    """Two different frames under the same ids give different embeddings; the model saves and reloads."""
    config = vla_config("smoke")
    config.visual_features = "keypoints"
    config.visual_keypoints = 4
    torch.manual_seed(0)
    model = VLADecoder(config, layout).eval()
    g = config.image_tokens
    code = layout.to_global("visual", [3]).item()
    ids = torch.tensor([[layout.boi_id] + [code] * g + [layout.eoi_id]])
    a, b = torch.rand(2, 1, 1, 3, config.image_size, config.image_size) * 2 - 1
    with torch.no_grad():
        ea, eb = model.embed(ids, images=a), model.embed(ids, images=b)
    assert not torch.allclose(ea[0, 1 : 1 + g], eb[0, 1 : 1 + g])
    torch.testing.assert_close(ea[0, 0], eb[0, 0])  # boi is not a visual token
    model.save_pretrained(tmp_path)
    loaded = VLADecoder.from_pretrained(tmp_path, "cpu").eval()
    with torch.no_grad():
        torch.testing.assert_close(loaded.embed(ids, images=a), ea)


def test_instruction_film_conditions_the_cells_on_the_prompts_text(layout, tmp_path):
    """With ``visual_film`` the same frame under two instructions gives two sets of cell
    features; FiLM starts as the identity, so an untrained stem is the unconditioned one."""
    config = vla_config("smoke")
    config.visual_film = True
    torch.manual_seed(0)
    model = VLADecoder(config, layout).eval()
    g = config.image_tokens
    image = [layout.boi_id] + [layout.to_global("visual", [3]).item()] * g + [layout.eoi_id]
    ids = torch.tensor([layout.to_global("text", [1, 2]).tolist() + image, layout.to_global("text", [5, 6]).tolist() + image])
    frame = (torch.rand(1, 1, 3, config.image_size, config.image_size) * 2 - 1).expand(2, -1, -1, -1, -1)
    cells = slice(3, 3 + g)
    with torch.no_grad():
        untrained = model.embed(ids, images=frame)[:, cells]
        torch.testing.assert_close(untrained[0], untrained[1])
        model.visual_stem.film.weight.normal_()
        conditioned = model.embed(ids, images=frame)[:, cells]
    assert not torch.allclose(conditioned[0], conditioned[1])
    model.save_pretrained(tmp_path)
    loaded = VLADecoder.from_pretrained(tmp_path, "cpu").eval()
    with torch.no_grad():
        torch.testing.assert_close(loaded.embed(ids, images=frame)[:, cells], conditioned)
