"""Sizes of the reference policies (``reference.state_bc`` / ``reference.pixel_bc`` in the config)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class _ChunkPolicyConfig:
    """What both reference policies share.

    Parameters:
        chunk_len: steps per predicted chunk (the decoder's l_a, set from ``finetune.chunk_len``).
        action_dim: action size of the benchmark.
        text_vocab: size of the instruction tokenizer's vocabulary.
        text_dim: width of the instruction embedding (mean of its token embeddings).
        hidden: width of the MLP head.
    """

    chunk_len: int = 10
    action_dim: int = 3
    text_vocab: int = 256
    text_dim: int = 64
    hidden: int = 512

    def __post_init__(self) -> None:
        for name in ("chunk_len", "action_dim", "text_vocab", "text_dim", "hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{type(self).__name__}.{name}={getattr(self, name)}: must be >= 1")


@dataclass
class StateBCConfig(_ChunkPolicyConfig):
    """`StateBC`: the privileged state and the instruction to a chunk.

    Parameters:
        state_dim: size of the privileged state vector.
        depth: hidden layers of the MLP head.
        encoder: ``"mlp"`` (the flat vector into the MLP) or ``"entities"`` (one token per
            entity slot, a transformer over them and the instruction, then the MLP head).
        segments: the vector's layout as ``[slots, values per slot]`` pairs, in order (the
            benchmark's, e.g. tabletop's ``STATE_SEGMENTS``); needed with ``"entities"``.
        entity_dim: width of the entity transformer.
        entity_layers: its layers.
        entity_heads: its attention heads.
    """

    state_dim: int = 97
    depth: int = 3
    encoder: str = "mlp"
    segments: list[list[int]] = field(default_factory=list)
    entity_dim: int = 128
    entity_layers: int = 2
    entity_heads: int = 4

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.encoder not in ("mlp", "entities"):
            raise ValueError(f"StateBCConfig.encoder={self.encoder!r}: expected 'mlp' or 'entities'")
        if self.encoder == "entities":
            covered = sum(int(slots) * int(width) for slots, width in self.segments)
            if covered != self.state_dim:
                raise ValueError(f"StateBCConfig.segments cover {covered} values, state_dim is {self.state_dim}")
            if self.entity_dim % self.entity_heads:
                raise ValueError(f"StateBCConfig.entity_dim={self.entity_dim} is not a multiple of entity_heads={self.entity_heads}")


@dataclass
class PixelBCConfig(_ChunkPolicyConfig):
    """`PixelBC`: GroupNorm convolutions to a quarter-resolution map, FiLM by the instruction,
    spatial-softmax keypoints, and an MLP head.

    Parameters:
        image_size: square input size in pixels (a multiple of 4).
        width: channels at half resolution (the first, strided, convolution has half of them;
            the quarter-resolution ones twice as many); a multiple of 2 * ``groups``.
        keypoints: spatial-softmax keypoints (each gives an expected ``(x, y)``).
        groups: GroupNorm groups.
        shift: random translation of up to this many pixels in training (augmentation).
    """

    image_size: int = 64
    width: int = 32
    keypoints: int = 32
    groups: int = 8
    shift: int = 2
