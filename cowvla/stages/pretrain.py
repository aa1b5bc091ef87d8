"""Stage ``pretrain``: teach the decoder to think in latent motion (paper §3.3).

Layouts (``pretrain.layout``), all over the action-free ``video`` split:
- ``latent``: ``[T, v1, Q, vf]`` — the query regresses the extractor's latent of the clip
  (z_m, z_s or Wan z; ``pretrain.target``) and CE is taken on v1 / vf (``use_v1``/``use_vf``);
- ``multiframe``: world-model baselines without Q, ``[T, v1, …, vK]`` (UniVLA 6 frames, CoT-VLA 2);
- ``latent_action``: ``[T, v1, codes]`` — the LAPA / villa-X latent-action ids of the clip.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from cowvla.data.frames import SplitFrames, load_split
from cowvla.models.vla.sequences import build_latent_action_pretrain, build_multiframe_pretrain, build_pretrain
from cowvla.stages.base import MODEL_FILES, StageContext, plain
from cowvla.stages.latents import LatentCache, node
from cowvla.stages.vla_common import (
    VLATraining, batch_maker, build_decoder, layout_for, save_decoder, text_ids, training_metrics,
)
from cowvla.stages.vq import load_tokens
from cowvla.training.loop import train


def uses_latent(cfg: DictConfig) -> bool:
    return cfg.pretrain.layout == "latent" and cfg.pretrain.target != "none"


def inputs(cfg: DictConfig) -> list[str]:
    names = ["data", "vq"]
    if uses_latent(cfg):
        names.append(node("pretrain"))
    if cfg.pretrain.layout == "latent_action":
        names.append("lam")
    return names


def config_slice(cfg: DictConfig) -> dict:
    return {
        "pretrain": plain(cfg.pretrain),
        "vla": plain(cfg.model.vla),
        "layout": layout_for(cfg).to_dict(),
        "lme_frames": cfg.lme.clip_len,
        "seed": cfg.seed,
        "files": MODEL_FILES,
    }


def span(cfg: DictConfig) -> int:
    """Steps from the first to the last frame a pre-training sample looks at, plus one."""
    pre = cfg.pretrain
    if pre.layout == "multiframe":
        return (pre.n_frames - 1) * pre.frame_gap + 1
    if pre.layout == "latent_action":
        lam = cfg.lam
        return (lam.clip_frames - 1) * lam.frame_gap + 1
    return pre.clip_len


LATENT_SPLIT = "video"


def latent_span(cfg: DictConfig) -> int:
    return span(cfg)


def window_geometry(cfg: DictConfig) -> dict:
    return {"stride": cfg.pretrain.window_stride}


def windows(cfg: DictConfig, split: SplitFrames) -> np.ndarray:
    """``(M, 2)`` (episode, t) of every pre-training sample."""
    return sample_starts(split.lengths, span(cfg), cfg.pretrain.window_stride)


def sample_starts(lengths: np.ndarray, span_len: int, stride: int) -> np.ndarray:
    """``(M, 2)`` (episode, t) for every window wholly inside an episode, ``t`` every ``stride``."""
    rows = [np.stack([np.full(len(ts), e), ts], 1) for e, n in enumerate(lengths)
            if len(ts := np.arange(0, n - span_len + 1, stride))]
    return np.concatenate(rows).astype(np.int64)


def build(ctx: StageContext, out: Path) -> dict:
    cfg, pre = ctx.cfg, ctx.cfg.pretrain
    layout = layout_for(cfg)
    data_dir = ctx.input_path("data")
    video = load_split(data_dir / "video")
    tokens = load_tokens(ctx.input_path("vq"), "video")
    text = text_ids(data_dir)
    span_len = span(cfg)
    starts = windows(cfg, video)
    flat = video.offsets[starts[:, 0]] + starts[:, 1]
    instructions = [video.dataset.instructions[e] for e in starts[:, 0]]

    latents = None
    if uses_latent(cfg):
        latents = LatentCache.load(ctx.input_path("latents")).latents
    if pre.layout == "latent":
        sequences = [
            build_pretrain(text(ins), tokens[i], tokens[i + span_len - 1] if pre.use_vf else None, layout,
                           use_query=uses_latent(cfg))
            for ins, i in zip(instructions, flat)
        ]
    elif pre.layout == "multiframe":
        sequences = [
            build_multiframe_pretrain(text(ins), [tokens[i + k * pre.frame_gap] for k in range(pre.n_frames)], layout)
            for ins, i in zip(instructions, flat)
        ]
    else:
        from cowvla.stages.lam import load_lam_ids

        codes = load_lam_ids(ctx.input_path("lam"), starts, video)
        sequences = [
            build_latent_action_pretrain(text(ins), tokens[i], c, layout)
            for ins, i, c in zip(instructions, flat, codes)
        ]
    group_weights = {"visual_first": float(pre.use_v1), "visual_future": float(pre.use_vf or pre.layout == "multiframe"),
                     "latent_action": 1.0}
    model = build_decoder(cfg, layout, latents.shape[1] if latents is not None else 0,
                          pre.latent_weight if latents is not None else 0.0, group_weights)
    result = train(VLATraining(model), batch_maker(sequences, layout, latents), len(sequences), pre.optim, out,
                   ctx.tracker, seed=cfg.seed, device=ctx.device, desc="pretrain")
    save_decoder(model, out, {"stage": "pretrain", "latent_dim": 0 if latents is None else int(latents.shape[1])})
    return training_metrics(sequences, model, result)
