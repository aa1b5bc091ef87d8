"""Stage ``lam``: train a latent-action model (LAPA / villa-X style baselines) and cache its ids.

Clips are ``lam.clip_frames`` frames ``lam.frame_gap`` steps apart from the ``video`` split
(LAPA uses the first and last: a pair ~0.6 s apart; villa-X every transition). After training,
the ids of the clip starting at every step of every episode are cached (``ids.npy``, flat over
the split's frames; clips running past an episode end repeat its last frame) for pre-training.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from cowvla.models.lam import FRAMES, LAPA, LAPAConfig, VillaX, VillaXConfig, codebook_usage
from cowvla.stages.base import MODEL_DIR, MODEL_FILES, StageContext, plain
from cowvla.data.frames import SplitFrames, load_split, to_tensor
from cowvla.data.samplers import window_starts
from cowvla.training.loop import train

VERSION = 2  # of what this stage computes: bump it when that changes (it enters the artifact key)

ENCODE_BATCH = 128
NONE = "none"  # lam.kind of a variant without a latent-action model


@dataclass(frozen=True)
class LatentActionModel:
    """One ``lam.kind``: its model and config classes, and how a clip becomes flat ids ``(B, n)``."""

    model: type
    config: type
    encode: Callable[[torch.nn.Module, torch.Tensor], torch.Tensor]


MODELS: dict[str, LatentActionModel] = {
    # a frame pair: the first and last frame of the clip
    "lapa": LatentActionModel(LAPA, LAPAConfig, lambda model, frames: model.encode_ids(frames[:, 0], frames[:, -1])),
    # every transition of the clip, in order
    "villa_x": LatentActionModel(VillaX, VillaXConfig, lambda model, frames: model.encode_ids(frames.movedim(1, 2)).flatten(1)),
}


def config_slice(cfg: DictConfig) -> dict:
    return {"lam": plain(cfg.lam), "model": plain(cfg.model[cfg.lam.kind]), "seed": cfg.seed, "files": MODEL_FILES}


def clip_rows(split: SplitFrames, cfg: DictConfig) -> np.ndarray:
    """``(N, clip_frames)`` flat frame indices of the clip from every step of the split."""
    every_step = window_starts(split.lengths, split.lengths - 1)
    return split.rows(every_step, np.arange(cfg.lam.clip_frames) * cfg.lam.frame_gap)


def _batch(split: SplitFrames, rows: np.ndarray) -> dict:
    return {FRAMES: to_tensor(split.frames[rows])}  # (B, T, 3, H, W)


@torch.no_grad()
def encode_ids(model, kind: str, frames: torch.Tensor) -> torch.Tensor:
    """``frames (B, T, 3, H, W)`` → flat ids ``(B, n)`` (see `MODELS`)."""
    return MODELS[kind].encode(model, frames)


def load_lam_ids(artifact_dir: Path, rows: np.ndarray) -> np.ndarray:
    """The cached ids of the clips starting at flat frame ``rows`` of the video split."""
    return np.load(artifact_dir / "ids.npy")[rows]


def build(ctx: StageContext, out: Path) -> dict:
    cfg, kind = ctx.cfg, ctx.cfg.lam.kind
    model = MODELS[kind].model(MODELS[kind].config(**plain(cfg.model[kind])))
    video = load_split(ctx.input_path("data") / "video")
    rows = clip_rows(video, cfg)
    result = train(model, lambda draw: _batch(video, rows[draw.indices]), len(rows), cfg.lam.optim, out, ctx.tracker,
                   seed=cfg.seed, perf=cfg.perf, device=ctx.device, desc=f"lam {kind}")
    model.eval()
    ids = []
    for i in tqdm(range(0, len(rows), ENCODE_BATCH), desc="lam ids", leave=False):
        ids.append(encode_ids(model, kind, _batch(video, rows[i : i + ENCODE_BATCH])[FRAMES].to(ctx.device)).cpu())
    ids = torch.cat(ids)
    np.save(out / "ids.npy", ids.numpy().astype(np.int32))
    model.save_pretrained(out / MODEL_DIR)
    usage = codebook_usage(ids, model.config.codebook_size)
    return {"codes_per_clip": int(ids.shape[1]), **{f"codebook_{k}": v for k, v in usage.items()},
            **{f"final/{k}": v for k, v in result.final_metrics.items()}}
