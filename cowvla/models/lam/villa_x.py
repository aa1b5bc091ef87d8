"""villa-X-style latent-action model (Chen et al., 2025, "villa-X", Sec. 3.1, LAM: IDM + visual FDM).

A clip ``(B, 3, T, H, W)`` is patch-embedded frame by frame; for every transition
``t -> t+1`` a set of ``n_tokens`` learned query tokens is placed at time ``t+1``. One
transformer encodes frame patches and queries jointly under a block-causal temporal mask (a
token at time ``tau`` attends only to tokens at times ``<= tau``), so the latents of transition
``t -> t+1`` depend on frames ``0..t+1`` only. Queries are quantised (villa-X: 4 tokens,
32 codes) and the visual FDM reconstructs frame ``t+1`` from frame ``t`` and that
transition's latents.

Not reproduced: villa-X's proprio FDM (predicting robot states/actions from the latents),
since the ablation batches carry video only.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from cowvla.models.lam.base import FRAMES, LAMConfig, LAMOutput, LatentCode, LatentQuantizer, lam_losses
from cowvla.models.lam.layers import FrameDecoder, PatchEmbed, Transformer, init_weights
from cowvla.models.pretrained import Pretrained


@dataclass
class VillaXConfig(LAMConfig):
    """villa-X hyperparameters (see :class:`LAMConfig` for the shared fields).

    Parameters:
        n_tokens: latent tokens per transition (villa-X: 4).
        codebook_size: codebook entries (villa-X: 32).
        max_frames: longest clip the learned time embedding covers.
    """

    n_tokens: int = 4
    codebook_size: int = 32
    max_frames: int = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.max_frames < 2:
            raise ValueError(f"max_frames={self.max_frames} must be >= 2 (one transition)")


class VillaX(Pretrained, nn.Module):
    """Multi-frame latent-action model with causal temporal attention.

    Parameters:
        config: :class:`VillaXConfig`.
    """

    config_class = VillaXConfig

    def __init__(self, config: VillaXConfig):
        super().__init__()
        self.config = c = config
        self.patch_embed = PatchEmbed(c.image_size, c.patch_size, c.channels, c.width)
        self.time_embed = nn.Parameter(0.02 * torch.randn(c.max_frames, c.width))
        self.queries = nn.Parameter(0.02 * torch.randn(c.n_tokens, c.width))
        self.encoder = Transformer(c.encoder_depth, c.width, c.heads, c.mlp_ratio)
        self.quantizer = LatentQuantizer(c)
        self.decoder = FrameDecoder(
            c.image_size, c.patch_size, c.channels, c.width, c.decoder_depth, c.heads, c.mlp_ratio
        )
        self.apply(init_weights)

    def _causal_mask(self, T: int, n_patches: int, device: torch.device) -> torch.Tensor:
        """Bool (S, S) mask over [frame patches by time, queries by time]; True = may attend."""
        patch_time = torch.arange(T, device=device).repeat_interleave(n_patches)  # (T*N,)
        query_time = torch.arange(1, T, device=device).repeat_interleave(self.config.n_tokens)  # ((T-1)*n,)
        time = torch.cat([patch_time, query_time])  # (S,)
        return time[None, :] <= time[:, None]

    def _features(self, clip: torch.Tensor) -> torch.Tensor:
        """(B, 3, T, H, W) -> pre-quantisation query outputs (B, T-1, n_tokens, width)."""
        B, C, T, H, W = clip.shape
        if not 2 <= T <= self.config.max_frames:
            raise ValueError(f"clip has T={T} frames; need 2 <= T <= max_frames={self.config.max_frames}")
        n = self.config.n_tokens
        patches = self.patch_embed(clip.transpose(1, 2).flatten(0, 1))  # (B*T, N, D)
        N, D = patches.shape[1:]
        patches = patches.view(B, T, N, D) + self.time_embed[:T, None]  # (B, T, N, D)
        # the queries of transition t -> t+1 live at time t+1
        queries = self.queries + self.time_embed[1:T, None]  # (T-1, n, D)
        tokens = torch.cat([patches.flatten(1, 2), queries.flatten(0, 1).expand(B, -1, -1)], dim=1)  # (B, S, D)
        tokens = self.encoder(tokens, mask=self._causal_mask(T, N, clip.device))
        return tokens[:, T * N :].reshape(B, T - 1, n, D)

    def encode(self, clip: torch.Tensor) -> LatentCode:
        """Quantise every transition of ``clip`` (B, 3, T, H, W) without touching the codebook."""
        return self.quantizer(self._features(clip), update_codebook=False)

    def encode_ids(self, clip: torch.Tensor) -> torch.Tensor:
        """Latent-action ids (B, T-1, n_tokens), int64 in ``[0, codebook_size)``."""
        return self.encode(clip).ids

    def decode(self, frames: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
        """Predict frames ``t+1`` (B, 3, T-1, H, W) from frames ``t`` (B, 3, T-1, H, W) and ids (B, T-1, n_tokens)."""
        return self._reconstruct(frames, self.quantizer.latents_from_ids(ids))

    def _reconstruct(self, frames: torch.Tensor, latents: torch.Tensor) -> torch.Tensor:
        """Visual FDM per transition: (B, 3, T-1, H, W) and (B, T-1, n, D) -> (B, 3, T-1, H, W)."""
        B, C, Tm1, H, W = frames.shape
        recon = self.decoder(frames.transpose(1, 2).flatten(0, 1), latents.flatten(0, 1))  # (B*(T-1), C, H, W)
        return recon.view(B, Tm1, C, H, W).transpose(1, 2)

    def forward(self, clip: torch.Tensor) -> LAMOutput:
        """Encode all transitions, quantise (EMA update in training mode), reconstruct frames 1..T-1."""
        code = self.quantizer(self._features(clip), update_codebook=self.training)
        recon = self._reconstruct(clip[:, :, :-1], code.latents)
        return LAMOutput(
            recon=recon, target=clip[:, :, 1:], ids=code.ids, commit_loss=code.commit_loss, latents=code.latents
        )

    def training_losses(self, batch: dict[str, torch.Tensor], step: int) -> tuple[torch.Tensor, dict[str, float]]:
        """Loss on ``batch["frames"]`` (B, T, 3, H, W): every consecutive transition of the clip.

        ``step`` is part of the shared training contract; the LAM objective does not depend on it.
        """
        out = self(batch[FRAMES].transpose(1, 2))  # (B, T, 3, H, W) -> (B, 3, T, H, W)
        return lam_losses(out, self.config.commitment_weight, self.config.codebook_size)
