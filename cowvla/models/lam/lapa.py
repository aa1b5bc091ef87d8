"""LAPA-style latent-action model (Ye et al., 2024, "Latent Action Pretraining from Videos", Sec. 3.1).

A frame pair ``(x_t, x_{t+k})`` is patch-embedded, tagged with a frame embedding and encoded
jointly with ``n_tokens`` learned query tokens; the queries' outputs are vector-quantised into
``n_tokens`` ids from a small codebook (LAPA: 4 tokens, 8 codes). A decoder reconstructs
``x_{t+k}`` from ``x_t`` by cross-attending to the quantised latents.

Deviations from the reference LAQ, chosen for a small CPU model: one joint space-time
transformer instead of factorised spatial/temporal stacks; learned query read-out instead of
pooling the ``last - first`` token difference; an EMA codebook with usage-based dead-code
replacement (``vector_quantize_pytorch.VectorQuantize``) instead of NSVQ with scheduled resets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import torch
from torch import nn

from cowvla.models.lam.base import FRAMES, LAMConfig, LAMOutput, LatentCode, LatentQuantizer, lam_losses
from cowvla.models.lam.layers import FrameDecoder, PatchEmbed, Transformer, init_weights
from cowvla.models.pretrained import ANY_VALUE, Pretrained


@dataclass
class LAPAConfig(LAMConfig):
    """LAPA hyperparameters (see :class:`LAMConfig` for the shared fields). The pair's distance
    in time is the clip's (``lam.frame_gap`` steps): the model sees its first and last frame.

    Parameters:
        n_tokens: latent tokens per frame pair (LAPA: 4).
        codebook_size: codebook entries (LAPA: 8).
    """

    RETIRED: ClassVar[dict[str, Any]] = {"frame_gap": ANY_VALUE}  # never read by the model

    n_tokens: int = 4
    codebook_size: int = 8


class LAPA(Pretrained, nn.Module):
    """Frame-pair latent-action model.

    Parameters:
        config: :class:`LAPAConfig`.
    """

    config_class = LAPAConfig

    def __init__(self, config: LAPAConfig):
        super().__init__()
        self.config = c = config
        self.patch_embed = PatchEmbed(c.image_size, c.patch_size, c.channels, c.width)
        self.frame_embed = nn.Parameter(0.02 * torch.randn(2, c.width))  # tags x_t vs x_{t+k}
        self.queries = nn.Parameter(0.02 * torch.randn(c.n_tokens, c.width))
        self.encoder = Transformer(c.encoder_depth, c.width, c.heads, c.mlp_ratio)
        self.quantizer = LatentQuantizer(c)
        self.decoder = FrameDecoder(
            c.image_size, c.patch_size, c.channels, c.width, c.decoder_depth, c.heads, c.mlp_ratio
        )
        self.apply(init_weights)

    def _features(self, x_t: torch.Tensor, x_tk: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) pair -> pre-quantisation query outputs (B, n_tokens, width)."""
        B = x_t.shape[0]
        first = self.patch_embed(x_t) + self.frame_embed[0]  # (B, N, D)
        last = self.patch_embed(x_tk) + self.frame_embed[1]  # (B, N, D)
        queries = self.queries.expand(B, -1, -1)  # (B, n_tokens, D)
        tokens = self.encoder(torch.cat([first, last, queries], dim=1))  # (B, 2N + n_tokens, D)
        return tokens[:, -self.config.n_tokens :]

    def encode(self, x_t: torch.Tensor, x_tk: torch.Tensor) -> LatentCode:
        """Quantise the transition ``x_t -> x_tk`` (each (B, 3, H, W)) without touching the codebook."""
        return self.quantizer(self._features(x_t, x_tk), update_codebook=False)

    def encode_ids(self, x_t: torch.Tensor, x_tk: torch.Tensor) -> torch.Tensor:
        """Latent-action ids (B, n_tokens), int64 in ``[0, codebook_size)``."""
        return self.encode(x_t, x_tk).ids

    def decode(self, x_t: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
        """Predict ``x_{t+k}`` (B, 3, H, W) from ``x_t`` (B, 3, H, W) and ids (B, n_tokens)."""
        return self.decoder(x_t, self.quantizer.latents_from_ids(ids))

    def forward(self, x_t: torch.Tensor, x_tk: torch.Tensor) -> LAMOutput:
        """Encode, quantise (EMA codebook update in training mode) and reconstruct ``x_tk``."""
        code = self.quantizer(self._features(x_t, x_tk), update_codebook=self.training)
        recon = self.decoder(x_t, code.latents)
        return LAMOutput(recon=recon, target=x_tk, ids=code.ids, commit_loss=code.commit_loss, latents=code.latents)

    def training_losses(self, batch: dict[str, torch.Tensor], step: int) -> tuple[torch.Tensor, dict[str, float]]:
        """Loss on ``batch["frames"]`` (B, T, 3, H, W): pair = first and last frame of each clip.

        ``step`` is part of the shared training contract; the LAM objective does not depend on it.
        """
        frames = batch[FRAMES]
        out = self(frames[:, 0], frames[:, -1])
        return lam_losses(out, self.config.commitment_weight, self.config.codebook_size)
