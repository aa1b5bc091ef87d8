"""The unified VLA decoder: config, model with motion query, sequence layouts, decoding (paper §3)."""

from cowvla.models.vla.config import LOSS_GROUPS, BackboneConfig, VLAConfig, paper_layout
from cowvla.models.vla.decoder import VLADecoder, VLAOutput
from cowvla.models.vla.generation import (
    GeneratedTokens,
    generate_action_chunks,
    generate_visual_tokens,
    predict_latent,
)
from cowvla.models.vla.sequences import (
    Sequence,
    build_action_prompt,
    build_finetune,
    build_latent_action_pretrain,
    build_multiframe_pretrain,
    build_pretrain,
    collate,
)

__all__ = [
    "LOSS_GROUPS", "BackboneConfig", "VLAConfig", "paper_layout",
    "VLADecoder", "VLAOutput", "GeneratedTokens", "generate_action_chunks", "generate_visual_tokens",
    "predict_latent", "Sequence", "build_action_prompt", "build_finetune", "build_latent_action_pretrain",
    "build_multiframe_pretrain", "build_pretrain", "collate",
]
