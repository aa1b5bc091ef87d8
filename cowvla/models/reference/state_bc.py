"""`StateBC`: privileged state + instruction → an action chunk (the ladder's top rung)."""

from __future__ import annotations

import torch
from torch import nn

from cowvla.models.reference.config import StateBCConfig
from cowvla.models.reference.instruction import InstructionEmbedding
from cowvla.models.pretrained import Pretrained


class StateBC(Pretrained, nn.Module):
    """An MLP over the privileged state and the instruction embedding.

    Parameters:
        config: `StateBCConfig`.

    ``forward(state (B, state_dim), text_ids (B, L)) -> (B, chunk_len, action_dim)`` in action units.
    """

    config_class = StateBCConfig

    def __init__(self, config: StateBCConfig):
        super().__init__()
        self.config = config
        self.text = InstructionEmbedding(config.text_vocab, config.text_dim)
        layers: list[nn.Module] = []
        width = config.state_dim + config.text_dim
        for _ in range(config.depth):
            layers += [nn.Linear(width, config.hidden), nn.GELU()]
            width = config.hidden
        layers.append(nn.Linear(width, config.chunk_len * config.action_dim))
        self.mlp = nn.Sequential(*layers)

    def forward(self, state: torch.Tensor, text_ids: torch.Tensor) -> torch.Tensor:
        h = torch.cat([state, self.text(text_ids)], dim=1)
        return self.mlp(h).view(len(state), self.config.chunk_len, self.config.action_dim)
