"""Model configs for unit tests, read from the composed presets (``conf/model/<family>/<preset>.yaml``):
the one place model sizes live.

``lme_config("smoke", num_frames=8)`` is ``model.vidtwin`` of the smoke preset, with overrides.
Keys the pipeline derives from other stages (the latent size the decoder regresses, the VQ grid
it embeds) and the extractor's clip length, which the smoke unit tests keep short, take the
values below unless overridden.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from omegaconf import OmegaConf

from cowvla.config.compose import compose
from cowvla.models.lme import LMEConfig, VAELossConfig, WanConfig
from cowvla.models.vla import VLAConfig
from cowvla.models.vq import VQConfig

UNIT = {
    ("vidtwin", "smoke"): {"num_frames": 4},
    ("wan", "smoke"): {"num_frames": 5},
    ("vla", "smoke"): {"latent_dim": 16, "image_tokens": 16},  # the smoke VQ grid, 32 px / 8
    ("vla", "cpu"): {"latent_dim": 64, "image_tokens": 64},  # the cpu VQ grid, 64 px / 8
    ("vla", "paper"): {"latent_dim": 1792},
}


@lru_cache
def _models(preset: str, wan: bool) -> dict:
    overrides = [f"preset={preset}", *(["ablation=wan_latent"] if wan else [])]  # Wan clips are 1+4k frames
    return OmegaConf.to_container(compose(overrides).model, resolve=True)


def model_section(family: str, preset: str, **overrides: Any) -> dict:
    return {**_models(preset, family == "wan")[family], **UNIT.get((family, preset), {}), **overrides}


def lme_config(preset: str = "cpu", **overrides: Any) -> LMEConfig:
    return LMEConfig(**model_section("vidtwin", preset, **overrides))


def wan_config(preset: str = "cpu", **overrides: Any) -> WanConfig:
    return WanConfig(**model_section("wan", preset, **overrides))


def vae_loss_config(preset: str = "cpu", **overrides: Any) -> VAELossConfig:
    return VAELossConfig(**model_section("vae_loss", preset, **overrides))


def vq_config(preset: str = "cpu", **overrides: Any) -> VQConfig:
    return VQConfig(**model_section("vq", preset, **overrides))


def vla_config(preset: str = "cpu", **overrides: Any) -> VLAConfig:
    return VLAConfig(**model_section("vla", preset, **overrides))
