"""Sizes of the reference policies (``reference.state_bc`` / ``reference.pixel_bc`` in the config)."""

from __future__ import annotations

from dataclasses import dataclass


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
    """`StateBC`: an MLP from the privileged state and the instruction to a chunk.

    Parameters:
        state_dim: size of the privileged state vector.
        depth: hidden layers of the MLP.
    """

    state_dim: int = 97
    depth: int = 3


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
