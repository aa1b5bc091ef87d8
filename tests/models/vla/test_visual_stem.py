"""The decoder's convolutional stem: the visual tokens of an observed image read its pixels."""

from __future__ import annotations

import torch

from cowvla.models.vla import VLADecoder
from tests.presets import vla_config


def test_decoder_with_conv_features_uses_the_pixels(layout, tmp_path):
    """Two different frames under the same ids give different embeddings of their visual tokens
    (and the same of the rest); the model saves and reloads."""
    config = vla_config("smoke")
    assert config.visual_features == "conv"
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
