"""Stage ``pretrain``: teach the decoder to think in latent motion (paper §3.3).

Layouts (``pretrain.layout``, the `LAYOUTS` registry), all over the action-free ``video`` split:
- ``latent``: ``[T, v1, Q, vf]`` — the query regresses the extractor's latent of the clip
  (z_m, z_s or Wan z; ``pretrain.target``) and CE is taken on v1 / vf (``use_v1``/``use_vf``);
- ``multiframe``: world-model baselines without Q, ``[T, v1, …, vK]`` (UniVLA 6 frames, CoT-VLA 2);
- ``latent_action``: ``[T, v1, codes]`` — the LAPA / villa-X latent-action ids of the clip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from cowvla.data.frames import SplitFrames, load_split
from cowvla.data.samplers import window_starts
from cowvla.models.vla.sequences import Sequence, build_latent_action_pretrain, build_multiframe_pretrain, build_pretrain
from cowvla.stages.base import MODEL_FILES, StageContext, plain
from cowvla.stages.lam import load_lam_ids
from cowvla.stages.latents import NO_TARGET, LatentCache, node
from cowvla.stages.vla_common import (
    VLASetup, batch_maker, build_decoder, layout_for, observed_images, save_decoder, text_ids, train_setup,
    training_metrics,
)
from cowvla.stages.vq import load_tokens
from cowvla.tokenizers.vocab import VocabLayout

VERSION = 2  # of what this stage computes: bump it when that changes (it enters the artifact key)


def uses_latent(cfg: DictConfig) -> bool:
    return cfg.pretrain.layout == "latent" and cfg.pretrain.target != NO_TARGET


def inputs(cfg: DictConfig) -> list[str]:
    names = ["data", "vq"]
    if uses_latent(cfg):
        names.append(node("pretrain"))
    if LAYOUTS[cfg.pretrain.layout].needs:
        names.append(LAYOUTS[cfg.pretrain.layout].needs)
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


@dataclass(frozen=True)
class Layout:
    """One pre-training layout.

    Parameters:
        span: steps from the first to the last frame a sample looks at, plus one.
        sequences: ``(ctx, layout, video, starts, tokens, prompts) -> [Sequence]``, one per start.
        needs: the upstream stage it reads besides data and vq, if any.
    """

    span: Callable[[DictConfig], int]
    sequences: Callable[..., list[Sequence]]
    needs: str | None = None


def _latent(ctx: StageContext, layout: VocabLayout, video: SplitFrames, starts: np.ndarray, tokens, prompts) -> list:
    cfg = ctx.cfg
    rows = video.rows(starts, np.array([0, span(cfg) - 1]))  # (M, 2): v1, vf
    return [build_pretrain(p, tokens[first], tokens[last] if cfg.pretrain.use_vf else None, layout,
                           use_query=uses_latent(cfg))
            for p, (first, last) in zip(prompts, rows)]


def _multiframe(ctx: StageContext, layout: VocabLayout, video: SplitFrames, starts: np.ndarray, tokens, prompts) -> list:
    pre = ctx.cfg.pretrain
    rows = video.rows(starts, np.arange(pre.n_frames) * pre.frame_gap)  # (M, K)
    return [build_multiframe_pretrain(p, [tokens[i] for i in r], layout) for p, r in zip(prompts, rows)]


def _latent_action(ctx: StageContext, layout: VocabLayout, video: SplitFrames, starts: np.ndarray, tokens,
                   prompts) -> list:
    first = video.rows(starts, np.array([0]))[:, 0]
    codes = load_lam_ids(ctx.input_path("lam"), first)
    return [build_latent_action_pretrain(p, tokens[i], c, layout) for p, i, c in zip(prompts, first, codes)]


LAYOUTS: dict[str, Layout] = {
    "latent": Layout(lambda cfg: cfg.pretrain.clip_len, _latent),
    "multiframe": Layout(lambda cfg: (cfg.pretrain.n_frames - 1) * cfg.pretrain.frame_gap + 1, _multiframe),
    "latent_action": Layout(lambda cfg: (cfg.lam.clip_frames - 1) * cfg.lam.frame_gap + 1, _latent_action,
                            needs="lam"),
}


def span(cfg: DictConfig) -> int:
    """Steps from the first to the last frame a pre-training sample looks at, plus one."""
    return LAYOUTS[cfg.pretrain.layout].span(cfg)


LATENT_SPLIT = "video"


def latent_span(cfg: DictConfig) -> int:
    return span(cfg)


def window_geometry(cfg: DictConfig) -> dict:
    return {"stride": cfg.pretrain.window_stride}


def windows(cfg: DictConfig, split: SplitFrames) -> np.ndarray:
    """``(M, 2)`` (episode, t) of every pre-training sample."""
    return window_starts(split.lengths, split.lengths - span(cfg), cfg.pretrain.window_stride)


def setup(ctx: StageContext) -> VLASetup:
    """The decoder, the sequences and the batches this stage trains on."""
    cfg, pre = ctx.cfg, ctx.cfg.pretrain
    layout = layout_for(cfg)
    data_dir = ctx.input_path("data")
    video = load_split(data_dir / "video")
    tokens = load_tokens(ctx.input_path("vq"), "video")
    text = text_ids(data_dir)
    starts = windows(cfg, video)
    prompts = [text(video.dataset.instructions[e]) for e in starts[:, 0]]
    latents = LatentCache.load(ctx.input_path("latents")).latents if uses_latent(cfg) else None
    sequences = LAYOUTS[pre.layout].sequences(ctx, layout, video, starts, tokens, prompts)
    group_weights = {"visual_first": float(pre.use_v1), "visual_future": float(pre.use_vf or pre.layout == "multiframe"),
                     "latent_action": 1.0}
    model = build_decoder(cfg, layout, latents.shape[1] if latents is not None else 0,
                          pre.latent_weight if latents is not None else 0.0, group_weights)
    # The first image of every layout (v1) is the observation; with visual features it is read as pixels too.
    observed = observed_images(cfg, video, video.rows(starts, np.array([0])))
    return VLASetup(model, sequences, batch_maker(sequences, layout, latents, observed), pre.optim, "pretrain")


def build(ctx: StageContext, out: Path) -> dict:
    prepared = setup(ctx)
    result = train_setup(ctx, prepared, out)
    latent_dim = prepared.model.config.latent_dim if uses_latent(ctx.cfg) else 0
    save_decoder(prepared.model, out, {"stage": "pretrain", "latent_dim": latent_dim})
    return training_metrics(prepared.sequences, prepared.model, result, prepared.optim.batch_size)
