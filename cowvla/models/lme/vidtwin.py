"""Latent motion extractor (LME): a VidTwin-style structure/motion video VAE (paper §3.2).

clip V_{1:f} (B, 3, f, H, W) in [-1, 1]
  → encoder → z (B, d_z, f, h, w)
  → structure branch: a Q-Former with n_q queries over the f frames of each spatial position,
    conv downsampling → z_s (B, d_s, n_q, h_s, w_s)
  → motion branch: stride-2 convs → z′ (B, d_z, f, h_m, w_m); mean over height and over width
    → a shared conv head → z_m^h (B, d_m, f, w_m), z_m^w (B, d_m, f, h_m);
    concatenated and flattened → z_m (B, D_m), D_m = f·d_m·(h_m + w_m)
  → each part is upsampled back to (B, d_z, f, h, w) (convs + MLPs), the three are summed,
    and the decoder maps the sum to the clip.

The branches follow VidTwin's released ``VidAutoEncoderQformerCompactSymVidVAE`` (VidTok
repository, folder ``vidtwin``) layer for layer, with two deliberate differences:

- *Encoder/decoder*: VidTwin uses a 16-layer spatio-temporal transformer over 16×16 patches.
  Here they are factorised (2+1)-D conv nets (``blocks.py``) behind a patch_size×patch_size
  space-to-depth stem: on a 2-core CPU a conv net at 16×16 tokens per frame trains in minutes,
  while attention over f·h·w tokens per clip costs far more for the same width.
- *Where the averaging sits*: the paper writes z′ with d_m channels and averages it; VidTwin
  (and this code) averages the d_z-channel z′ over H and over W first and only then applies the
  motion head that maps to d_m (mean and log-variance), shared by both directions.

The VAE posterior sits on the three parts, as in VidTwin (a diagonal Gaussian for z_s, z_m^h
and z_m^w, KL summed over the three); z itself is deterministic.

The weights of the branches' convs and linears (outside the Q-Former) start from He (fan-in,
ReLU) init rather than PyTorch's default (uniform, a = √5), which shrinks activations by about
√6 per ReLU layer; the motion branch reaches the decoder through a spatial mean and four such
layers. With the default, the decoder learned to ignore z_m on the built-in benchmark: swapping
it moved the decoded clip by 0.03 pixel levels after 400 cpu steps, against 4.3 with He init
(same seed and data). Neither the paper nor VidTwin's release says how the branches start.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from cowvla.models.lme.blocks import FrameConv, VideoDecoder, VideoEncoder
from cowvla.models.lme.config import LMEConfig
from cowvla.models.lme.distributions import DiagonalGaussian
from cowvla.models.lme.qformer import QFormer
from cowvla.models.pretrained import Pretrained


def he_init(module: nn.Module) -> None:
    """He (fan-in, ReLU) weights for every conv and linear layer in ``module``; biases keep
    PyTorch's default."""
    for layer in module.modules():
        if isinstance(layer, (nn.Conv2d, nn.Linear)):
            nn.init.kaiming_normal_(layer.weight, nonlinearity="relu")


@dataclass
class LMEEncoding:
    """The disentangled latents of a batch of clips.

    Parameters:
        z_s: ``(B, d_s, n_q, h_s, w_s)`` structure latent (paper 4×16×7×7).
        z_m_h: ``(B, d_m, f, w_m)`` motion latent averaged over height, z_m^h (paper 8×16×7).
        z_m_w: ``(B, d_m, f, h_m)`` motion latent averaged over width, z_m^w (paper 8×16×7).
        posterior_s: posterior of z_s (mean and log-variance, same shape as z_s).
        posterior_m_h: posterior of z_m^h.
        posterior_m_w: posterior of z_m^w.

    ``z_s``, ``z_m_h``, ``z_m_w`` are posterior samples when encoded with ``sample=True``,
    else the posterior means.
    """

    z_s: torch.Tensor
    z_m_h: torch.Tensor
    z_m_w: torch.Tensor
    posterior_s: DiagonalGaussian
    posterior_m_h: DiagonalGaussian
    posterior_m_w: DiagonalGaussian

    def kl(self) -> torch.Tensor:
        """``(B,)`` KL of the three posteriors to N(0, I), each summed over its elements."""
        return self.posterior_s.kl() + self.posterior_m_h.kl() + self.posterior_m_w.kl()


@dataclass
class LMEOutput:
    """Result of ``LatentMotionExtractor.forward``.

    Parameters:
        recon: ``(B, C, f, H, W)`` reconstruction of the input clip.
        enc: the latents the reconstruction was decoded from.
        kl: ``(B,)`` KL term, ``enc.kl()``.
    """

    recon: torch.Tensor
    enc: LMEEncoding
    kl: torch.Tensor


class StructureBranch(nn.Module):
    """z -> posterior of z_s, and z_s -> its (B, d_z, f, h, w) contribution to the decoder input."""

    def __init__(self, config: LMEConfig):
        super().__init__()
        d_z, q, c = config.latent_channels, config.qformer_dim, config.structure_channels
        self.qformer = QFormer(config.num_queries, q, d_z, config.qformer_layers, config.qformer_heads,
                               config.qformer_ffn_dim, config.qformer_cross_every)
        self.logvar_range = (config.logvar_min, config.logvar_max)
        # Encode side: VidTwin conv_in, content_downsample_blocks, bottle_down.
        self.conv_in = nn.Conv2d(q, c, 3, padding=1)
        down: list[nn.Module] = []
        for _ in range(config.structure_down_blocks):
            down += [nn.Conv2d(c, 2 * c, 3, stride=2, padding=1), nn.ReLU()]
            c *= 2
        self.down = nn.Sequential(*down)
        self.to_moments = nn.Conv2d(c, 2 * config.structure_latent_channels, 3, padding=1)
        # Decode side: VidTwin bottle_up, content_upsample_blocks, conv_out, cont_emb.
        self.from_latent = nn.Sequential(nn.Conv2d(config.structure_latent_channels, c, 3, padding=1), nn.ReLU())
        up: list[nn.Module] = []
        for _ in range(config.structure_down_blocks):
            up += [nn.Conv2d(c, c // 2, 3, padding=1), nn.ReLU(), nn.Upsample(scale_factor=2)]
            c //= 2
        self.up = nn.Sequential(*up)
        self.conv_out = nn.Conv2d(c, q, 3, padding=1)
        self.to_channels = nn.Sequential(nn.Linear(q, d_z), nn.ReLU())
        self.to_frames = nn.Sequential(nn.Linear(config.num_queries, config.num_frames), nn.ReLU())
        for part in (self.conv_in, self.down, self.to_moments, self.from_latent, self.up, self.conv_out,
                     self.to_channels, self.to_frames):  # the Q-Former keeps its own (post-LayerNorm) init
            he_init(part)

    def encode(self, z: torch.Tensor) -> DiagonalGaussian:
        B, C, T, h, w = z.shape
        seq = z.permute(0, 3, 4, 2, 1).reshape(B * h * w, T, C)  # one f-frame sequence per position
        pooled = self.qformer(seq)  # (B·h·w, n_q, q)
        n_q, q = pooled.shape[1:]
        grid = pooled.view(B, h, w, n_q, q).permute(0, 3, 4, 1, 2).reshape(B * n_q, q, h, w)
        moments = self.to_moments(self.down(self.conv_in(grid)))  # (B·n_q, 2·d_s, h_s, w_s)
        moments = moments.view(B, n_q, *moments.shape[1:]).transpose(1, 2)  # (B, 2·d_s, n_q, h_s, w_s)
        return DiagonalGaussian.from_moments(moments, *self.logvar_range)

    def expand(self, z_s: torch.Tensor) -> torch.Tensor:
        B, d_s, n_q, hs, ws = z_s.shape
        grid = z_s.transpose(1, 2).reshape(B * n_q, d_s, hs, ws)
        grid = self.conv_out(self.up(self.from_latent(grid)))  # (B·n_q, q, h, w)
        _, q, h, w = grid.shape
        tokens = self.to_channels(grid.view(B, n_q, q, h, w).permute(0, 3, 4, 1, 2))  # (B, h, w, n_q, d_z)
        frames = self.to_frames(tokens.transpose(-1, -2))  # (B, h, w, d_z, f): queries -> frames
        return frames.permute(0, 3, 4, 1, 2)  # (B, d_z, f, h, w)


class MotionBranch(nn.Module):
    """z -> posteriors of (z_m^h, z_m^w), and (z_m^h, z_m^w) -> their decoder contribution
    (summed or multiplied, ``motion_fusion``)."""

    def __init__(self, config: LMEConfig):
        super().__init__()
        d_z, d_m, h = config.latent_channels, config.motion_latent_channels, config.latent_size
        self.logvar_range = (config.logvar_min, config.logvar_max)
        down: list[nn.Module] = []
        for _ in range(config.motion_down_blocks):
            down += [FrameConv(d_z, d_z, 3, stride=2, padding=1), nn.ReLU()]
        self.down = nn.Sequential(*down)
        # Shared by both directions: a 3×3 conv over the (f, w_m) or (f, h_m) plane.
        self.head = nn.Conv2d(d_z, 2 * d_m, 3, padding=1)
        self.embed = nn.Sequential(nn.Linear(d_m, d_z), nn.ReLU(), nn.Linear(d_z, d_z), nn.ReLU())
        self.up = nn.Sequential(nn.Linear(config.motion_size, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU())
        self.fusion = config.motion_fusion
        he_init(self)

    def encode(self, z: torch.Tensor) -> tuple[DiagonalGaussian, DiagonalGaussian]:
        z_prime = self.down(z)  # z′: (B, d_z, f, h_m, w_m)
        mean_over_h = z_prime.mean(dim=3)  # μ_h(z′): (B, d_z, f, w_m)
        mean_over_w = z_prime.mean(dim=4)  # μ_w(z′): (B, d_z, f, h_m)
        return (DiagonalGaussian.from_moments(self.head(mean_over_h), *self.logvar_range),
                DiagonalGaussian.from_moments(self.head(mean_over_w), *self.logvar_range))

    def _expand_axis(self, z_m: torch.Tensor) -> torch.Tensor:
        """``(B, d_m, f, s_m)`` -> ``(B, d_z, f, s)``: MLP over channels, then over the spatial axis."""
        v = self.embed(z_m.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)  # (B, d_z, f, s_m)
        return self.up(v)

    def expand(self, z_m_h: torch.Tensor, z_m_w: torch.Tensor) -> torch.Tensor:
        v_h = self._expand_axis(z_m_h).unsqueeze(3)  # (B, d_z, f, 1, w): constant along height
        v_w = self._expand_axis(z_m_w).unsqueeze(4)  # (B, d_z, f, h, 1): constant along width
        return v_h * v_w if self.fusion == "product" else v_h + v_w  # (B, d_z, f, h, w)


class LatentMotionExtractor(Pretrained, nn.Module):
    """The LME: ``encode`` / ``decode`` / part-wise decoding / cross-reconstruction.

    Parameters:
        config: an :class:`LMEConfig` (sizes per preset: ``vidtwin`` in ``conf/model/lme/<preset>.yaml``).
    """

    config_class = LMEConfig

    def __init__(self, config: LMEConfig):
        super().__init__()
        self.config = config
        self.encoder = VideoEncoder(config)
        self.structure = StructureBranch(config)
        self.motion = MotionBranch(config)
        self.decoder = VideoDecoder(config)

    def _check_clip(self, clip: torch.Tensor) -> None:
        c = self.config
        expected = (c.in_channels, c.num_frames, c.image_size, c.image_size)
        if clip.dim() != 5 or tuple(clip.shape[1:]) != expected:
            raise ValueError(
                f"LME expects clips of shape (B, {', '.join(map(str, expected))}), got {tuple(clip.shape)}"
            )

    def encode(self, clip: torch.Tensor, sample: bool = False, generator: torch.Generator | None = None,
               still_structure: torch.Tensor | bool | None = None) -> LMEEncoding:
        """``clip`` (B, C, f, H, W) in [-1, 1] -> latents; posterior means unless ``sample``.

        ``still_structure`` (B,) bool: these clips take z_s from their first frame held still;
        ``True``: all of them.
        """
        self._check_clip(clip)
        z = self.encoder(clip)  # (B, d_z, f, h, w)
        z_structure = z
        if still_structure is True:
            z_structure = self.encoder(clip[:, :, :1].expand(-1, -1, clip.shape[2], -1, -1))
        elif isinstance(still_structure, torch.Tensor) and still_structure.any():
            still = clip[still_structure, :, :1].expand(-1, -1, clip.shape[2], -1, -1)
            z_structure = z.index_put((still_structure,), self.encoder(still))
        post_s = self.structure.encode(z_structure)
        post_h, post_w = self.motion.encode(z)
        pick = (lambda p: p.sample(generator)) if sample else (lambda p: p.mean)
        return LMEEncoding(pick(post_s), pick(post_h), pick(post_w), post_s, post_h, post_w)

    def z_m(self, enc: LMEEncoding) -> torch.Tensor:
        """Flattened latent motion z_m (B, D_m): [z_m^h ‖ z_m^w] along the spatial axis, then flattened."""
        return torch.cat([enc.z_m_h, enc.z_m_w], dim=-1).flatten(1)  # (B, d_m·f·(w_m + h_m))

    def split_z_m(self, z_m: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Inverse of :meth:`z_m`: (B, D_m) -> (z_m^h (B, d_m, f, w_m), z_m^w (B, d_m, f, h_m))."""
        d_m, f, s = self.config.motion_shape
        if z_m.dim() != 2 or z_m.shape[1] != self.config.motion_dim:
            raise ValueError(f"z_m must be (B, {self.config.motion_dim}), got {tuple(z_m.shape)}")
        z_m_h, z_m_w = z_m.view(-1, d_m, f, 2 * s).split(s, dim=-1)
        return z_m_h, z_m_w

    def decode(self, z_s: torch.Tensor, z_m_h: torch.Tensor, z_m_w: torch.Tensor) -> torch.Tensor:
        """All three parts -> clip (B, C, f, H, W)."""
        return self.decoder(self.structure.expand(z_s) + self.motion.expand(z_m_h, z_m_w))

    def decode_structure_only(self, z_s: torch.Tensor) -> torch.Tensor:
        """Decode z_s alone (the paper's "S. Recon.").

        The motion part's contribution to the summed decoder input is left out (it is zero), as
        VidTwin's ``only_part='content'`` does. Decoding zeroed motion *latents* instead would
        still add the motion MLPs' output at zero input (their biases), which is not "no motion".
        """
        return self.decoder(self.structure.expand(z_s))

    def decode_motion_only(self, z_m_h: torch.Tensor, z_m_w: torch.Tensor) -> torch.Tensor:
        """Decode (z_m^h, z_m^w) alone (the paper's "M. Recon."); the structure contribution is zero."""
        return self.decoder(self.motion.expand(z_m_h, z_m_w))

    def cross_reconstruct(self, clip_structure: torch.Tensor, clip_motion: torch.Tensor) -> torch.Tensor:
        """Structure of ``clip_structure`` + motion of ``clip_motion`` (posterior means) -> clip."""
        a, b = self.encode(clip_structure), self.encode(clip_motion)
        return self.decode(a.z_s, b.z_m_h, b.z_m_w)

    @torch.no_grad()
    def swap_effects(self, clip: torch.Tensor) -> dict[str, float]:
        """How much each part drives the decoded clip: the mean absolute change (0–255 pixel
        units) when every clip's structure, or its motion, is replaced by its batch neighbour's.

        A motion effect near 0 says the decoder ignores z_m (the motion branch has collapsed),
        so cross-reconstruction cannot move anything. Needs at least two clips.
        """
        if len(clip) < 2:
            raise ValueError(f"swap_effects needs at least 2 clips to swap between, got {len(clip)}")
        enc = self.encode(clip)
        base = self.decode(enc.z_s, enc.z_m_h, enc.z_m_w)
        other_s, other_h, other_w = (z.roll(1, dims=0) for z in (enc.z_s, enc.z_m_h, enc.z_m_w))
        swapped = {"structure": self.decode(other_s, enc.z_m_h, enc.z_m_w),
                   "motion": self.decode(enc.z_s, other_h, other_w)}
        return {name: float((out.clamp(-1, 1) - base.clamp(-1, 1)).abs().mean() * 127.5) for name, out in swapped.items()}

    def forward(self, clip: torch.Tensor) -> LMEOutput:
        """Reconstruct ``clip``; in training mode decodes a posterior sample if ``sample_posterior``,
        and takes z_s of a ``still_structure_prob`` share of the clips from their first frame."""
        still = None
        if self.training and self.config.still_structure_prob >= 1:
            still = True
        elif self.training and self.config.still_structure_prob > 0:
            still = torch.rand(len(clip), device=clip.device) < self.config.still_structure_prob
        enc = self.encode(clip, sample=self.training and self.config.sample_posterior, still_structure=still)
        return LMEOutput(recon=self.decode(enc.z_s, enc.z_m_h, enc.z_m_w), enc=enc, kl=enc.kl())

    def last_layer(self) -> nn.Parameter:
        """The decoder's final conv weight, where the GAN's adaptive weight compares gradients."""
        return self.decoder.conv_out.weight
