"""Latent motion extractor (VidTwin-style structure/motion VAE, paper §3.2) and the Wan 2.1 VAE baseline."""

from cowvla.models.lme.config import LMEConfig, VAELossConfig, WanConfig
from cowvla.models.lme.distributions import DiagonalGaussian
from cowvla.models.lme.losses import PatchDiscriminator, VAELoss
from cowvla.models.lme.lpips import LPIPS
from cowvla.models.lme.vidtwin import LatentMotionExtractor, LMEEncoding, LMEOutput
from cowvla.models.lme.wan import WanEncoding, WanOutput, WanVAE

__all__ = [
    "DiagonalGaussian",
    "LMEConfig",
    "LMEEncoding",
    "LMEOutput",
    "LPIPS",
    "LatentMotionExtractor",
    "PatchDiscriminator",
    "VAELoss",
    "VAELossConfig",
    "WanConfig",
    "WanEncoding",
    "WanOutput",
    "WanVAE",
]
