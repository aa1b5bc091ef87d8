"""`StateBC`: privileged state + instruction → an action chunk (the ladder's top rung)."""

from __future__ import annotations

import torch
from torch import nn

from cowvla.models.reference.config import StateBCConfig
from cowvla.models.reference.instruction import InstructionEmbedding
from cowvla.models.pretrained import Pretrained


class EntityEncoder(nn.Module):
    """The state vector as one token per entity slot, with the instruction as one more token,
    through a small transformer; ``(B, state_dim), (B, text_dim) -> (B, 2 * entity_dim)``
    (the instruction token's output and the mean of the entity tokens').

    Which of three look-alike cubes is the leftmost is a comparison between slots; a flat MLP
    must learn it for every slot order, attention over slots compares them directly. Each slot
    has its own learned embedding, so a one-hot that points at a slot (the held object) can
    be matched to that slot's token.
    """

    def __init__(self, config: StateBCConfig):
        super().__init__()
        d = config.entity_dim
        self.segments = [(int(slots), int(width)) for slots, width in config.segments]
        self.embed = nn.ModuleList(nn.Linear(width, d) for _, width in self.segments)
        self.slot = nn.Parameter(torch.zeros(sum(slots for slots, _ in self.segments), d))
        nn.init.normal_(self.slot, std=0.02)
        self.text = nn.Linear(config.text_dim, d)
        layer = nn.TransformerEncoderLayer(d, config.entity_heads, 4 * d, dropout=0.0, activation="gelu",
                                           batch_first=True, norm_first=True)
        self.transformer = nn.TransformerEncoder(layer, config.entity_layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d)

    def forward(self, state: torch.Tensor, text: torch.Tensor) -> torch.Tensor:
        tokens, start = [], 0
        for (slots, width), embed in zip(self.segments, self.embed):
            tokens.append(embed(state[:, start : start + slots * width].reshape(len(state), slots, width)))
            start += slots * width
        entities = torch.cat(tokens, dim=1) + self.slot
        h = self.norm(self.transformer(torch.cat([self.text(text).unsqueeze(1), entities], dim=1)))
        return torch.cat([h[:, 0], h[:, 1:].mean(1)], dim=1)


class StateBC(Pretrained, nn.Module):
    """An MLP head over the privileged state (flat, or through `EntityEncoder`) and the
    instruction embedding.

    Parameters:
        config: `StateBCConfig`.

    ``forward(state (B, state_dim), text_ids (B, L)) -> (B, chunk_len, action_dim)`` in action units.
    """

    config_class = StateBCConfig

    def __init__(self, config: StateBCConfig):
        super().__init__()
        self.config = config
        self.text = InstructionEmbedding(config.text_vocab, config.text_dim)
        self.entities = EntityEncoder(config) if config.encoder == "entities" else None
        layers: list[nn.Module] = []
        width = 2 * config.entity_dim if self.entities is not None else config.state_dim + config.text_dim
        for _ in range(config.depth):
            layers += [nn.Linear(width, config.hidden), nn.GELU()]
            width = config.hidden
        layers.append(nn.Linear(width, config.chunk_len * config.action_dim))
        self.mlp = nn.Sequential(*layers)

    def forward(self, state: torch.Tensor, text_ids: torch.Tensor) -> torch.Tensor:
        text = self.text(text_ids)
        h = self.entities(state, text) if self.entities is not None else torch.cat([state, text], dim=1)
        return self.mlp(h).view(len(state), self.config.chunk_len, self.config.action_dim)
