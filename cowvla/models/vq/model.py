"""Visual tokenizer: a VQGAN-style ``diffusers.VQModel`` that turns frames into code ids (paper §3.2).

Frames (B, 3, H, W) in [-1, 1] become ``tokens_per_image`` ids in raster order (row by row of
the latent grid); ids decode back to frames through the codebook
(``VQModel.decode(..., force_not_quantize=True)`` with ``lookup_from_codebook=True``).
Training uses reconstruction + codebook + commitment losses with a straight-through estimator;
perceptual and adversarial terms are not implemented.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from diffusers import VQModel
from torch import nn

from cowvla.models.vq.config import VQConfig
from cowvla.metrics.image import psnr
from cowvla.models.vq.losses import codebook_usage, quantisation_losses, reconstruction_loss
from cowvla.models.pretrained import Pretrained

IMAGES = "images"  # batch key: (B, 3, H, W) float in [-1, 1]


@dataclass
class VQOutput:
    """Result of a training forward pass.

    Attributes:
        reconstruction: (B, 3, H, W) decoded frames (unclamped).
        ids: (B, tokens_per_image) code ids in raster order.
        codebook_loss: scalar ``||sg(z) − e||²``.
        commitment_loss: scalar ``||z − sg(e)||²``.
    """

    reconstruction: torch.Tensor
    ids: torch.Tensor
    codebook_loss: torch.Tensor
    commitment_loss: torch.Tensor


class VisualTokenizer(Pretrained, nn.Module):
    """Frame ⇄ code-id tokenizer around ``diffusers.VQModel``; see ``VQConfig`` for parameters."""

    config_class = VQConfig

    def __init__(self, config: VQConfig):
        super().__init__()
        self.config = config
        levels = len(config.block_out_channels)
        self.vq = VQModel(
            in_channels=3,
            out_channels=3,
            down_block_types=("DownEncoderBlock2D",) * levels,
            up_block_types=("UpDecoderBlock2D",) * levels,
            block_out_channels=config.block_out_channels,
            layers_per_block=config.layers_per_block,
            latent_channels=config.latent_channels,
            sample_size=config.image_size,
            num_vq_embeddings=config.codebook_size,
            norm_num_groups=config.norm_num_groups,
            vq_embed_dim=config.vq_embed_dim,
            norm_type=config.norm_type,
            mid_block_add_attention=config.mid_block_add_attention,
            lookup_from_codebook=True,
        )
        # Training state saved with the state dict: whether the codebook was set from data, and
        # each code's EMA assignment count (mean 1 when usage is uniform) for dead-code restarts.
        self.register_buffer("codebook_initialised", torch.tensor(config.codebook_init != "data"))
        self.register_buffer("code_usage", torch.ones(config.codebook_size))

    @property
    def codebook_size(self) -> int:
        return self.config.codebook_size

    @property
    def grid_size(self) -> int:
        return self.config.grid_size

    @property
    def tokens_per_image(self) -> int:
        return self.config.tokens_per_image

    # Tokenizing -----------------------------------------------------------------------------
    @torch.no_grad()
    def encode_ids(self, images: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) in [-1, 1] → LongTensor (B, tokens_per_image)."""
        self._check_images(images)
        _, ids = self._quantise(self.vq.encode(images).latents)
        return ids

    @torch.no_grad()
    def decode_ids(self, ids: torch.Tensor) -> torch.Tensor:
        """LongTensor (B, tokens_per_image) → frames (B, 3, H, W) clamped to [-1, 1]."""
        if ids.ndim != 2 or ids.shape[1] != self.tokens_per_image:
            raise ValueError(f"expected ids (B, {self.tokens_per_image}), got {tuple(ids.shape)}")
        if ids.numel() and (ids.min() < 0 or ids.max() >= self.codebook_size):
            raise ValueError(f"visual ids must lie in [0, {self.codebook_size}), got [{ids.min()}, {ids.max()}]")
        g = self.grid_size
        shape = (ids.shape[0], g, g, self.config.vq_embed_dim)
        frames = self.vq.decode(ids.reshape(-1), force_not_quantize=True, shape=shape).sample
        return frames.clamp(-1.0, 1.0)

    # Training -------------------------------------------------------------------------------
    def forward(self, images: torch.Tensor) -> VQOutput:
        self._check_images(images)
        latents = self.vq.encode(images).latents  # (B, C, g, g)
        if self.training and not bool(self.codebook_initialised):
            self._init_codebook_from(latents)
        codes, ids = self._quantise(latents)
        if self.training and self.config.dead_code_threshold_ratio > 0:
            self._restart_dead_codes(latents, ids)
        codebook, commitment = quantisation_losses(latents, codes)
        quantised = latents + (codes - latents).detach()  # straight-through estimator
        spatial = quantised if self.config.norm_type == "spatial" else None
        reconstruction = self.vq.decoder(self.vq.post_quant_conv(quantised), spatial)
        return VQOutput(reconstruction, ids, codebook, commitment)

    def training_losses(self, batch: dict[str, torch.Tensor], step: int) -> tuple[torch.Tensor, dict[str, float]]:
        """Weighted loss over ``batch["images"]`` and float metrics; ``step`` is unused (no schedules yet)."""
        c = self.config
        images = batch[IMAGES]
        out = self(images)
        recon = reconstruction_loss(out.reconstruction, images, c.reconstruction_loss)
        loss = (
            c.reconstruction_weight * recon
            + c.codebook_weight * out.codebook_loss
            + c.commitment_weight * out.commitment_loss
        )
        metrics = {
            "loss": loss.item(),
            "reconstruction": recon.item(),
            "codebook": out.codebook_loss.item(),
            "commitment": out.commitment_loss.item(),
            "psnr": psnr(out.reconstruction.detach().clamp(-1, 1), images, data_range=2.0).mean().item(),
            **codebook_usage(out.ids, self.codebook_size),
        }
        return loss, metrics

    # Internals ------------------------------------------------------------------------------
    def _quantise(self, latents: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Nearest codes (B, C, g, g), differentiable w.r.t. the codebook, and ids (B, g·g)."""
        b, c, g, _ = latents.shape
        _, _, (_, _, flat_ids) = self.vq.quantize(latents)  # flat_ids: (B·g·g,), raster order per image
        codes = self.vq.quantize.get_codebook_entry(flat_ids, (b, g, g, c))  # (B, C, g, g)
        return codes, flat_ids.reshape(b, g * g)

    @torch.no_grad()
    def _init_codebook_from(self, latents: torch.Tensor) -> None:
        """Set every code to a random encoder output of this batch."""
        self.vq.quantize.embedding.weight.copy_(_sample_vectors(latents, self.codebook_size))
        self.codebook_initialised.fill_(True)

    @torch.no_grad()
    def _restart_dead_codes(self, latents: torch.Tensor, ids: torch.Tensor) -> None:
        """Update EMA assignment counts; reset codes below the threshold to random encoder outputs.

        The codes returned for this batch were looked up before the reset, so this step's losses
        are unaffected; the new codes compete from the next step on.
        """
        k, decay = self.codebook_size, self.config.usage_decay
        counts = torch.bincount(ids.reshape(-1), minlength=k).to(self.code_usage) * k / ids.numel()
        self.code_usage.mul_(decay).add_((1 - decay) * counts)
        dead = self.code_usage < self.config.dead_code_threshold_ratio
        n_dead = int(dead.sum())
        if n_dead:
            self.vq.quantize.embedding.weight[dead] = _sample_vectors(latents, n_dead)
            self.code_usage[dead] = 1.0

    def _check_images(self, images: torch.Tensor) -> None:
        s = self.config.image_size
        if images.ndim != 4 or tuple(images.shape[1:]) != (3, s, s):
            raise ValueError(f"expected images (B, 3, {s}, {s}), got {tuple(images.shape)}")


def _sample_vectors(latents: torch.Tensor, n: int) -> torch.Tensor:
    """``n`` random latent vectors (n, C) of a batch (B, C, g, g); with replacement and a small
    jitter (so duplicates do not tie forever) when the batch holds fewer than ``n``."""
    vectors = latents.detach().permute(0, 2, 3, 1).reshape(-1, latents.shape[1])  # (B·g·g, C)
    if len(vectors) >= n:
        return vectors[torch.randperm(len(vectors), device=vectors.device)[:n]]
    chosen = vectors[torch.randint(len(vectors), (n,), device=vectors.device)]
    return chosen + 1e-3 * vectors.std() * torch.randn_like(chosen)
