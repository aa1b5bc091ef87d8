"""The instruction as one vector: the mean of its token embeddings (a bag of words).

The reference policies need grounding in the instruction, not a language model: a task's
instruction differs from the others' in a few words (the object, the place, the selector).
"""

from __future__ import annotations

import torch
from torch import nn


class InstructionEmbedding(nn.Module):
    """``(B, L)`` padded text ids (``-1`` = padding) → ``(B, dim)``."""

    def __init__(self, vocab: int, dim: int):
        super().__init__()
        self.table = nn.EmbeddingBag(vocab + 1, dim, mode="mean", padding_idx=vocab)
        self.vocab = vocab

    def forward(self, text_ids: torch.Tensor) -> torch.Tensor:
        return self.table(torch.where(text_ids < 0, torch.full_like(text_ids, self.vocab), text_ids))


def pad_text(ids: list[list[int]]) -> torch.Tensor:
    """Right-pad instruction ids with ``-1`` into ``(B, L_max)`` long."""
    width = max(1, max(len(x) for x in ids))
    out = torch.full((len(ids), width), -1, dtype=torch.long)
    for i, x in enumerate(ids):
        out[i, : len(x)] = torch.as_tensor(x, dtype=torch.long)
    return out
