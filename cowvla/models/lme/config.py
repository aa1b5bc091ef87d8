"""Configs of the latent motion extractor (LME), its Wan 2.1 baseline, and their shared VAE loss.

Every hyperparameter of ``vidtwin.py``, ``wan.py`` and ``losses.py`` lives in one of these
dataclasses; the field names are the config keys (``model.vidtwin.*``, ``model.wan.*``,
``model.vae_loss.*``). They hold no defaults: the values live in one place, one file per preset,
``conf/model/lme/<preset>.yaml``.

The ``paper`` preset reproduces the shapes of the paper's Implementation Details (§4.2):
224×224 clips of f = 16 frames, z_s of 4×16×7×7, z_m^h and z_m^w of 8×16×7, D_m = 1792.
Its widths follow the released VidTwin config ``vidtwin_structure_7_7_8_dynamics_7_8.yaml``
where our architecture has the same part (Q-Former, structure and motion branches); the
encoder/decoder are convolutional here (see ``vidtwin.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar


def _check_groups(name: str, channels: int, groups: int) -> None:
    if channels % groups:
        raise ValueError(f"norm_groups={groups} must divide {name}={channels}")


@dataclass
class LMEConfig:
    """VidTwin-style structure/motion video VAE (paper §3.2).

    Parameters:
        image_size: square frame side H = W in pixels.
        num_frames: frames per clip, f (paper 16). Fixed by the model: the structure decoder
            maps the n_q queries to exactly f frames.
        in_channels: image channels.
        patch_size: side of the space-to-depth patch embedding of the encoder stem (and of the
            pixel-shuffle at the decoder's end); VidTwin embeds 16×16 patches.
        channels: conv width of each resolution level of encoder/decoder, full resolution
            first; there is one ×2 down/upsampling between consecutive levels.
        num_res_blocks: (2+1)-D residual blocks per level.
        temporal_kernel: kernel size of the temporal convolution in each residual block (odd).
        norm_groups: GroupNorm groups in encoder/decoder; must divide every entry of ``channels``.
        latent_channels: d_z, channels of the encoder output z (d_z × f × h × w).
        num_queries: n_q learnable Q-Former queries (n_q ≤ f).
        qformer_dim: Q-Former hidden width (VidTwin ``query_hidden_size``).
        qformer_layers: Q-Former layers.
        qformer_heads: attention heads; must divide ``qformer_dim``.
        qformer_ffn_dim: Q-Former feed-forward width (VidTwin ``intermediate_size``).
        qformer_cross_every: a layer cross-attends to z when ``layer_idx % qformer_cross_every
            == 0`` (BLIP-2's ``cross_attention_frequency``; 1 = every layer).
        structure_channels: width after the structure branch's first conv (VidTwin ``init_ch``);
            doubled by each structure downsampling block.
        structure_down_blocks: stride-2 conv blocks of the structure branch (VidTwin
            ``cont_num_blocks``); h_s = h / 2**structure_down_blocks.
        structure_latent_channels: d_s.
        motion_down_blocks: stride-2 conv blocks of the motion branch (VidTwin
            ``motion_num_blocks``); h_m = w_m = h / 2**motion_down_blocks.
        motion_latent_channels: d_m.
        motion_fusion: how the decoder input gets z_m^h and z_m^w, each upsampled to a
            (d_z, f, w) / (d_z, f, h) feature: ``sum`` broadcasts them along height / width and
            adds them (VidTwin); ``product`` multiplies them, an outer product per channel and
            frame, so a cell is driven only where its column's and its row's features both are.
        still_structure_prob: in training mode, the share of clips whose z_s is encoded from their
            first frame held still (the motion still reads the moving clip), so the decoder must
            draw the arm where z_m puts it: cross-reconstruction (paper Fig. 4) as a training
            case. 0 (VidTwin): z_s always sees the clip the motion comes from. Outside training
            z_s reads the clip itself whatever the setting (``encode(still_structure=...)`` asks
            for the still frame's).
        sample_posterior: in training mode ``forward`` decodes a posterior sample (VidTok's
            ``DiagonalGaussianRegularizer(sample=True)``); otherwise it decodes the mean.
        logvar_min: lower clamp of the posterior log-variance (LDM's DiagonalGaussian).
        logvar_max: upper clamp of the posterior log-variance.
    """

    # A field earlier versions saved (see `cowvla.models.pretrained`): the motion branch reading
    # the change since the clip's first frame, a switch that is gone.
    RETIRED: ClassVar[dict[str, Any]] = {"motion_source": "latent"}

    image_size: int
    num_frames: int
    in_channels: int
    patch_size: int
    channels: tuple[int, ...]
    num_res_blocks: int
    temporal_kernel: int
    norm_groups: int
    latent_channels: int
    num_queries: int
    qformer_dim: int
    qformer_layers: int
    qformer_heads: int
    qformer_ffn_dim: int
    qformer_cross_every: int
    structure_channels: int
    structure_down_blocks: int
    structure_latent_channels: int
    motion_down_blocks: int
    motion_latent_channels: int
    motion_fusion: str
    still_structure_prob: float
    sample_posterior: bool
    logvar_min: float
    logvar_max: float

    def __post_init__(self) -> None:
        self.channels = tuple(int(c) for c in self.channels)
        if not self.channels:
            raise ValueError("channels must list at least one level")
        stride = self.patch_size * 2 ** (len(self.channels) - 1)
        if self.image_size % stride:
            raise ValueError(
                f"image_size={self.image_size} must be divisible by patch_size * 2**(len(channels)-1) = {stride}"
            )
        for name, blocks in (("structure_down_blocks", self.structure_down_blocks),
                             ("motion_down_blocks", self.motion_down_blocks)):
            if blocks < 0 or self.latent_size % 2**blocks:
                raise ValueError(f"{name}={blocks}: latent side h={self.latent_size} must be divisible by 2**{name}")
        for i, c in enumerate(self.channels):
            _check_groups(f"channels[{i}]", c, self.norm_groups)
        if self.qformer_dim % self.qformer_heads:
            raise ValueError(f"qformer_heads={self.qformer_heads} must divide qformer_dim={self.qformer_dim}")
        if not 1 <= self.num_queries <= self.num_frames:
            raise ValueError(f"num_queries={self.num_queries} must lie in [1, num_frames={self.num_frames}]")
        if self.temporal_kernel < 1 or self.temporal_kernel % 2 == 0:
            raise ValueError(f"temporal_kernel={self.temporal_kernel} must be odd and positive")
        if self.qformer_cross_every < 1 or self.qformer_layers < 1:
            raise ValueError(
                f"need qformer_layers >= 1 and qformer_cross_every >= 1, got {self.qformer_layers}, "
                f"{self.qformer_cross_every}"
            )
        if self.motion_fusion not in ("sum", "product"):
            raise ValueError(f"motion_fusion={self.motion_fusion!r} must be 'sum' or 'product'")
        if not 0.0 <= self.still_structure_prob <= 1.0:
            raise ValueError(f"still_structure_prob={self.still_structure_prob} must lie in [0, 1]")
        if self.logvar_min >= self.logvar_max:
            raise ValueError(f"logvar_min={self.logvar_min} must be below logvar_max={self.logvar_max}")

    @property
    def latent_size(self) -> int:
        """h = w, side of the encoder output z."""
        return self.image_size // (self.patch_size * 2 ** (len(self.channels) - 1))

    @property
    def structure_size(self) -> int:
        """h_s = w_s."""
        return self.latent_size // 2**self.structure_down_blocks

    @property
    def motion_size(self) -> int:
        """h_m = w_m."""
        return self.latent_size // 2**self.motion_down_blocks

    @property
    def structure_shape(self) -> tuple[int, int, int, int]:
        """Shape of z_s without the batch dim: (d_s, n_q, h_s, w_s)."""
        s = self.structure_size
        return (self.structure_latent_channels, self.num_queries, s, s)

    @property
    def motion_shape(self) -> tuple[int, int, int]:
        """Shape of z_m^h (d_m, f, w_m) and of z_m^w (d_m, f, h_m) without the batch dim."""
        return (self.motion_latent_channels, self.num_frames, self.motion_size)

    @property
    def motion_dim(self) -> int:
        """D_m = f × d_m × (h_m + w_m), the length of the flattened latent motion z_m."""
        return self.num_frames * self.motion_latent_channels * 2 * self.motion_size


@dataclass
class WanConfig:
    """Wan 2.1 VAE baseline (paper appendix, Table 6) around ``diffusers.AutoencoderKLWan``.

    Parameters:
        image_size: square frame side in pixels.
        num_frames: frames per clip; must be 1 + 4k (Wan encodes the first frame alone, then
            chunks of four).
        base_dim: width of the first level (diffusers ``base_dim``).
        z_dim: latent channels (diffusers ``z_dim``).
        dim_mult: width multipliers per level (diffusers ``dim_mult``).
        num_res_blocks: residual blocks per level.
        temporal_downsample: per downsampling whether time is halved too (diffusers spells it
            ``temperal_downsample``); exactly two entries must be true (4× in time), as the
            chunked encoder of diffusers assumes.
        sample_posterior: in training mode ``forward`` decodes a posterior sample.
    """

    image_size: int
    num_frames: int
    base_dim: int
    z_dim: int
    dim_mult: tuple[int, ...]
    num_res_blocks: int
    temporal_downsample: tuple[bool, ...]
    sample_posterior: bool

    def __post_init__(self) -> None:
        self.dim_mult = tuple(int(m) for m in self.dim_mult)
        self.temporal_downsample = tuple(bool(t) for t in self.temporal_downsample)
        if self.num_frames % 4 != 1:
            raise ValueError(f"Wan VAE clips need 1+4k frames (e.g. 17), got num_frames={self.num_frames}")
        if len(self.temporal_downsample) != len(self.dim_mult) - 1:
            raise ValueError(
                f"temporal_downsample has {len(self.temporal_downsample)} entries, need len(dim_mult)-1 = "
                f"{len(self.dim_mult) - 1}"
            )
        if sum(self.temporal_downsample) != 2:
            raise ValueError(f"temporal_downsample={self.temporal_downsample} must halve time exactly twice (4×)")
        if self.image_size % self.spatial_factor:
            raise ValueError(
                f"image_size={self.image_size} must be divisible by 2**(len(dim_mult)-1) = {self.spatial_factor}"
            )

    @property
    def spatial_factor(self) -> int:
        return 2 ** (len(self.dim_mult) - 1)

    @property
    def latent_shape(self) -> tuple[int, int, int, int]:
        """(z_dim, 1 + (f-1)/4, H/s, W/s) of the latent z without the batch dim."""
        side = self.image_size // self.spatial_factor
        return (self.z_dim, 1 + (self.num_frames - 1) // 4, side, side)

    @property
    def latent_dim(self) -> int:
        """D, the length of the flattened latent."""
        c, t, h, w = self.latent_shape
        return c * t * h * w


@dataclass
class VAELossConfig:
    """L_vae = L_rec + λ_p L_p + λ_GAN L_GAN + λ_KL L_KL (paper Eq. in §3.2), for the LME and Wan.

    Parameters:
        rec_loss: ``l1`` (VidTok's pixel loss) or ``l2``; reduced by the mean over all elements
            (paper appendix, Training Details).
        perceptual_weight: λ_p of the LPIPS term, per frame (VidTwin 0.05). Needs both LPIPS
            weight paths; there is no download.
        lpips_vgg_path: local torchvision ``vgg16`` state_dict (``features.*`` keys).
        lpips_lin_path: local LPIPS v0.1 ``vgg.pth`` (``lin{k}.model.1.weight`` keys).
        gan_weight: λ_GAN, multiplied with the adaptive weight (VidTwin ``disc_weight`` 0.05);
            0 builds no discriminator.
        disc_start: step from which the adversarial terms count (VidTwin 20001).
        disc_layers: strided layers of the PatchGAN discriminator.
        disc_channels: width of its first layer.
        adaptive_weight_max: clamp of ‖∇L_nll‖ / ‖∇L_g‖ at the decoder's last layer.
        adaptive_weight_eps: added to ‖∇L_g‖ in that ratio.
        kl_weight: λ_KL (paper 1e-6; VidTwin's release 1e-3); KL summed over latent elements,
            averaged over the batch.
        motion_weight: α of a per-pixel weight ``1 + α·m`` on the reconstruction term, where m is
            the pixel's distance from the clip's temporal mean, normalised to mean 1 over the
            clip; the weighted error is divided by the mean weight. 0 (the paper's plain mean)
            weights every pixel alike. Not in the paper: it stands in for the perceptual and
            adversarial terms the cpu preset leaves out, which are what make VidTwin draw small
            moving parts.
    """

    rec_loss: str
    perceptual_weight: float
    lpips_vgg_path: str | None
    lpips_lin_path: str | None
    gan_weight: float
    disc_start: int
    disc_layers: int
    disc_channels: int
    adaptive_weight_max: float
    adaptive_weight_eps: float
    kl_weight: float
    motion_weight: float

    def __post_init__(self) -> None:
        if self.rec_loss not in ("l1", "l2"):
            raise ValueError(f"rec_loss={self.rec_loss!r} must be 'l1' or 'l2'")
        if self.perceptual_weight > 0 and (self.lpips_vgg_path is None or self.lpips_lin_path is None):
            raise ValueError(
                f"perceptual_weight={self.perceptual_weight} needs local LPIPS weights: set lpips_vgg_path "
                f"(torchvision vgg16 state_dict) and lpips_lin_path (LPIPS v0.1 vgg.pth), or perceptual_weight=0"
            )
        if min(self.perceptual_weight, self.gan_weight, self.kl_weight, self.motion_weight) < 0:
            raise ValueError(
                f"loss weights must be >= 0, got perceptual_weight={self.perceptual_weight}, "
                f"gan_weight={self.gan_weight}, kl_weight={self.kl_weight}, motion_weight={self.motion_weight}"
            )
