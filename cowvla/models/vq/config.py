"""Configuration of the visual tokenizer (a VQGAN-style ``diffusers.VQModel``).

Its sizes per preset live in ``conf/model/vq/<preset>.yaml`` (``model.vq``):

| preset | image | downsampling | grid | tokens/frame | codebook |
|---|---|---|---|---|---|
| smoke | 32×32 | 8× | 4×4 | 16 | 64 |
| cpu | 64×64 | 8× | 8×8 | 64 | 512 |
| paper | 256×256 | 8× | 32×32 | 1024 | 32768 |

``paper`` follows the Emu3 vision tokenizer that CoWVLA inherits through UniVLA (8× spatial
compression, 32,768 codes, 4-dimensional codes, MoVQ-style spatially conditioned decoder norm);
Emu3's temporal layers are not reproduced: frames are tokenized one at a time.
"""

from __future__ import annotations

from dataclasses import dataclass

RECONSTRUCTION_LOSSES = ("l1", "mse")
NORM_TYPES = ("group", "spatial")


@dataclass
class VQConfig:
    """Hyperparameters of the visual tokenizer; the first block maps onto ``diffusers.VQModel``.

    Parameters:
        image_size: square input side in pixels.
        block_out_channels: encoder channels per resolution level (the decoder mirrors them); the
            image is halved between consecutive levels, so downsampling is ``2 ** (levels - 1)``.
        layers_per_block: ResNet blocks per level.
        latent_channels: channels of the encoder output and decoder input.
        vq_embed_dim: width of a codebook vector (``quant_conv`` maps latent → code width).
        codebook_size: number of codebook entries; ids lie in ``[0, codebook_size)``.
        norm_num_groups: GroupNorm groups; must divide every entry of ``block_out_channels``.
        mid_block_add_attention: self-attention in the encoder's and decoder's middle block.
        norm_type: ``"group"``, or ``"spatial"`` (MoVQ: decoder norms conditioned on the codes;
            needs ``vq_embed_dim == latent_channels`` and ``block_out_channels`` in multiples of 32,
            the group count diffusers' ``SpatialNorm`` hard-codes).
        reconstruction_loss: ``"l1"`` or ``"mse"`` between input and reconstruction.
        reconstruction_weight: weight of the reconstruction term.
        codebook_weight: weight of ``||sg(z) − e||²`` (moves codes towards encoder outputs).
        commitment_weight: weight of ``||z − sg(e)||²`` (VQ-VAE's beta; diffusers hard-codes 0.25
            and, in its legacy mode, applies it to the codebook term instead, so the losses are
            computed here).
        codebook_init: ``"uniform"`` (diffusers' U(−1/K, 1/K)) or ``"data"``: on the first training
            batch, codes are set to randomly chosen encoder outputs, which keeps most codes alive
            from the start instead of a few near-origin codes winning every assignment.
        dead_code_threshold_ratio: in training, a code whose EMA assignment count falls below
            this fraction of the mean count is reset to a random encoder output of the current
            batch (0 disables); without it most codes die as the encoder drifts early on.
        usage_decay: decay of the EMA assignment counts behind dead-code restarts.
    """

    image_size: int = 32
    block_out_channels: tuple[int, ...] = (16, 16, 32, 32)
    layers_per_block: int = 1
    latent_channels: int = 8
    vq_embed_dim: int = 8
    codebook_size: int = 64
    norm_num_groups: int = 8
    mid_block_add_attention: bool = False
    norm_type: str = "group"
    reconstruction_loss: str = "l1"
    reconstruction_weight: float = 1.0
    codebook_weight: float = 1.0
    commitment_weight: float = 0.25
    codebook_init: str = "data"
    dead_code_threshold_ratio: float = 0.1
    usage_decay: float = 0.9

    def __post_init__(self) -> None:
        self.block_out_channels = tuple(self.block_out_channels)  # YAML gives lists
        if self.image_size % self.downsampling:
            raise ValueError(f"image_size={self.image_size} must be divisible by downsampling={self.downsampling}")
        bad = [c for c in self.block_out_channels if c % self.norm_num_groups]
        if bad:
            raise ValueError(f"norm_num_groups={self.norm_num_groups} must divide block_out_channels {bad}")
        if self.norm_type not in NORM_TYPES:
            raise ValueError(f"norm_type={self.norm_type!r} must be one of {NORM_TYPES}")
        if self.norm_type == "spatial" and self.vq_embed_dim != self.latent_channels:
            raise ValueError(
                f"norm_type='spatial' needs vq_embed_dim == latent_channels, got {self.vq_embed_dim} "
                f"and {self.latent_channels}"
            )
        if self.norm_type == "spatial" and any(c % 32 for c in self.block_out_channels):
            raise ValueError(
                f"norm_type='spatial' needs block_out_channels in multiples of 32, got {self.block_out_channels}"
            )
        if self.reconstruction_loss not in RECONSTRUCTION_LOSSES:
            raise ValueError(f"reconstruction_loss={self.reconstruction_loss!r} must be one of {RECONSTRUCTION_LOSSES}")
        if self.codebook_init not in ("uniform", "data"):
            raise ValueError(f"codebook_init={self.codebook_init!r} must be 'uniform' or 'data'")
        if not 0.0 <= self.dead_code_threshold_ratio < 1.0:
            raise ValueError(f"dead_code_threshold_ratio={self.dead_code_threshold_ratio} must lie in [0, 1)")
        if not 0.0 <= self.usage_decay < 1.0:
            raise ValueError(f"usage_decay={self.usage_decay} must lie in [0, 1)")
        if self.codebook_size < 2:
            raise ValueError(f"codebook_size={self.codebook_size} must be at least 2")

    @property
    def downsampling(self) -> int:
        return 2 ** (len(self.block_out_channels) - 1)

    @property
    def grid_size(self) -> int:
        """Side of the token grid: ``image_size / downsampling``."""
        return self.image_size // self.downsampling

    @property
    def tokens_per_image(self) -> int:
        return self.grid_size**2
