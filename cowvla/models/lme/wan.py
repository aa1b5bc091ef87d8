"""Wan 2.1 video VAE baseline (paper appendix "Comparison with other Video VAE", Table 6).

The VLA regresses the flattened Wan latent z instead of z_m. This wraps
``diffusers.AutoencoderKLWan``: built from a small :class:`WanConfig` for CPU runs, or loaded
with :meth:`WanVAE.from_diffusers` from a local copy of the real weights.

Wan's causal encoder takes the first frame alone and then chunks of four, so a clip must have
1 + 4k frames; diffusers silently drops the frames of a trailing incomplete chunk (16 frames
would encode as 13), hence the explicit check. The latent has 1 + k frames and 2**(levels-1)×
smaller sides. The posterior is the same diagonal Gaussian as the LME's; its KL is summed over
every latent element (diffusers' own ``kl()`` sums only dims 1–3, which for a 5-D video latent
leaves the width axis unsummed).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from diffusers import AutoencoderKLWan
from torch import nn

from cowvla.models.lme.config import WanConfig
from cowvla.models.lme.distributions import DiagonalGaussian
from cowvla.models.pretrained import Pretrained


@dataclass
class WanEncoding:
    """Wan latents of a batch of clips.

    Parameters:
        latent: ``(B, z_dim, 1 + (f-1)/4, H/s, W/s)`` posterior sample or mean.
        posterior: the posterior (mean and log-variance of ``latent``'s shape).
    """

    latent: torch.Tensor
    posterior: DiagonalGaussian


@dataclass
class WanOutput:
    """Result of ``WanVAE.forward``.

    Parameters:
        recon: ``(B, C, f, H, W)`` reconstruction, clamped to [-1, 1] by diffusers.
        enc: the latents it was decoded from.
        kl: ``(B,)`` KL of the posterior to N(0, I).
    """

    recon: torch.Tensor
    enc: WanEncoding
    kl: torch.Tensor


def _build_vae(config: WanConfig) -> AutoencoderKLWan:
    return AutoencoderKLWan(
        base_dim=config.base_dim,
        z_dim=config.z_dim,
        dim_mult=list(config.dim_mult),
        num_res_blocks=config.num_res_blocks,
        temperal_downsample=list(config.temporal_downsample),
        scale_factor_spatial=config.spatial_factor,
    )


class WanVAE(Pretrained, nn.Module):
    """``encode`` (clip -> latent), ``z`` (latent -> flat (B, D)), ``decode``, ``forward``.

    Parameters:
        config: a :class:`WanConfig` (sizes per preset: ``wan`` in ``conf/model/lme/<preset>.yaml``).
        vae: an already built ``AutoencoderKLWan`` matching ``config`` (``from_diffusers``);
            ``None`` builds a randomly initialised one from ``config``.
    """

    config_class = WanConfig

    def __init__(self, config: WanConfig, vae: AutoencoderKLWan | None = None):
        super().__init__()
        self.config = config
        self.vae = vae if vae is not None else _build_vae(config)

    @classmethod
    def from_diffusers(cls, path: str | Path, image_size: int, num_frames: int, subfolder: str | None = None,
                       sample_posterior: bool = True) -> "WanVAE":
        """Load real weights from a local diffusers folder (e.g. ``Wan2.1-T2V-1.3B-Diffusers/vae``)."""
        vae = AutoencoderKLWan.from_pretrained(path, subfolder=subfolder, local_files_only=True)
        c = vae.config
        config = WanConfig(image_size=image_size, num_frames=num_frames, base_dim=c.base_dim, z_dim=c.z_dim,
                           dim_mult=tuple(c.dim_mult), num_res_blocks=c.num_res_blocks,
                           temporal_downsample=tuple(c.temperal_downsample), sample_posterior=sample_posterior)
        return cls(config, vae)

    def _check_clip(self, clip: torch.Tensor) -> None:
        if clip.dim() != 5:
            raise ValueError(f"Wan VAE expects clips (B, C, T, H, W), got shape {tuple(clip.shape)}")
        t = clip.shape[2]
        if t % 4 != 1:
            raise ValueError(
                f"Wan VAE clips need 1+4k frames (e.g. 17); got {t}, which diffusers would silently cut to "
                f"{1 + 4 * ((t - 1) // 4)}"
            )
        c = self.config
        if tuple(clip.shape[1:]) != (self.vae.config.in_channels, c.num_frames, c.image_size, c.image_size):
            raise ValueError(
                f"Wan VAE configured for (B, {self.vae.config.in_channels}, {c.num_frames}, {c.image_size}, "
                f"{c.image_size}) clips, got {tuple(clip.shape)}"
            )

    def encode(self, clip: torch.Tensor, sample: bool = False, generator: torch.Generator | None = None) -> WanEncoding:
        """``clip`` (B, C, 1+4k, H, W) in [-1, 1] -> latent; the posterior mean unless ``sample``."""
        self._check_clip(clip)
        dist = self.vae.encode(clip).latent_dist  # mean, logvar (clamped by diffusers): (B, z_dim, 1+k, h, w)
        posterior = DiagonalGaussian(dist.mean, dist.logvar)
        return WanEncoding(posterior.sample(generator) if sample else posterior.mean, posterior)

    def z(self, enc: WanEncoding) -> torch.Tensor:
        """Flattened latent (B, D), D = z_dim · (1+k) · h · w."""
        return enc.latent.flatten(1)

    def unflatten_z(self, z: torch.Tensor) -> torch.Tensor:
        """Inverse of :meth:`z`: (B, D) -> (B, z_dim, 1+k, h, w)."""
        if z.dim() != 2 or z.shape[1] != self.config.latent_dim:
            raise ValueError(f"z must be (B, {self.config.latent_dim}), got {tuple(z.shape)}")
        return z.view(-1, *self.config.latent_shape)

    def decode(self, latent: torch.Tensor) -> torch.Tensor:
        """``latent`` (B, z_dim, 1+k, h, w) -> clip (B, C, 1+4k, H, W)."""
        return self.vae.decode(latent).sample

    def forward(self, clip: torch.Tensor) -> WanOutput:
        enc = self.encode(clip, sample=self.training and self.config.sample_posterior)
        return WanOutput(recon=self.decode(enc.latent), enc=enc, kl=enc.posterior.kl())

    def last_layer(self) -> nn.Parameter:
        """The decoder's final conv weight (adaptive GAN weight)."""
        return self.vae.decoder.conv_out.weight
