"""Visual tokenizer sizes of the presets, and config checks."""

from __future__ import annotations

import pytest

from tests.presets import vq_config


@pytest.mark.parametrize(
    "name, image, grid, codebook",
    [("smoke", 32, 4, 64), ("cpu", 64, 8, 512), ("paper", 256, 32, 32768)],
)
def test_preset_grids(name, image, grid, codebook):
    cfg = vq_config(name)
    assert (cfg.image_size, cfg.grid_size, cfg.tokens_per_image, cfg.codebook_size) == (image, grid, grid**2, codebook)
    assert cfg.downsampling == 8


def test_preset_overrides_and_yaml_lists():
    cfg = vq_config("cpu", codebook_size=256, block_out_channels=[8, 16])
    assert cfg.codebook_size == 256 and cfg.block_out_channels == (8, 16) and cfg.grid_size == 32
    assert vq_config("cpu").codebook_size == 512


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"image_size": 36}, "divisible"),
        ({"norm_num_groups": 6}, "norm_num_groups"),
        ({"norm_type": "spatial", "vq_embed_dim": 4}, "vq_embed_dim == latent_channels"),
        ({"norm_type": "spatial", "latent_channels": 8}, "multiples of 32"),
        ({"norm_type": "layer"}, "norm_type"),
        ({"reconstruction_loss": "huber"}, "reconstruction_loss"),
        ({"codebook_init": "kmeans"}, "codebook_init"),
        ({"dead_code_threshold_ratio": 1.0}, "dead_code_threshold_ratio"),
        ({"usage_decay": 1.0}, "usage_decay"),
        ({"codebook_size": 1}, "codebook_size"),
    ],
)
def test_invalid_configs_report_the_offending_values(overrides, message):
    with pytest.raises(ValueError, match=message):
        vq_config("smoke", **overrides)
