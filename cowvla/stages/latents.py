"""Stage ``latents``: the extractor's z_m / z_s / Wan z for every window a VLA stage reads.

One ``latents`` artifact per consumer (``pretrain`` reads windows of the ``video`` split,
``finetune`` windows of the ``demos`` split), keyed by the extractor, the data, the target kind
and the consumer's window geometry, so the fine-tuning runs of a λ sweep share one cache and
pixels are encoded once. A consumer module says which windows it reads: ``LATENT_SPLIT``,
``latent_span(cfg)``, ``window_geometry(cfg)`` (what decides its windows, hashed) and
``windows(cfg, split)`` (the ``(M, 2)`` (episode, t) starts). A window of ``span`` frames is
resampled uniformly to the extractor's f frames (the paper samples 16 frames from the frames
its keyframes cover). Per-dimension mean and std are saved so targets can be standardised.

A consumer built right after its cache continues the cache's random stream (``feeds_next``):
its model is initialised after the extractor was constructed, exactly as when the cache was
built inside the consumer's own run, so results do not move with this stage's registration.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import ModuleType

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from cowvla.stages.base import Stage, StageContext
from cowvla.data.frames import SplitFrames, load_split, to_tensor
from cowvla.stages.lme import load_extractor

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)

NAME = "latents"
ENCODE_BATCH = 16
NO_TARGET = "none"  # pretrain.target of a variant whose query regresses nothing


@dataclass(frozen=True)
class Target:
    """One ``pretrain.target``: the ``lme.kind`` that encodes it, and ``(extractor, its encoding)
    -> (B, D)``, what the motion query regresses."""

    extractor: str
    latent: Callable


TARGETS: dict[str, Target] = {
    "motion": Target("vidtwin", lambda extractor, enc: extractor.z_m(enc)),  # z_m
    "structure": Target("vidtwin", lambda extractor, enc: enc.z_s.flatten(1)),  # z_s
    "wan": Target("wan", lambda extractor, enc: extractor.z(enc)),  # the Wan 2.1 VAE latent z
}


@dataclass
class LatentCache:
    """``latents[i]`` is the standardised target of window ``i``; ``mean``/``std`` undo it."""

    latents: np.ndarray  # (M, D) float32, standardised
    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def load(cls, path: Path) -> "LatentCache":
        data = np.load(path / "latents.npz")
        return cls(data["latents"], data["mean"], data["std"])


def window_rows(split: SplitFrames, starts: np.ndarray, span: int, n_frames: int) -> np.ndarray:
    """``(M, n_frames)`` flat frame indices: ``span`` steps from each (episode, t), resampled to f.

    ``starts`` is ``(M, 2)`` of (episode, t); steps past the episode end repeat its last frame.
    """
    return split.rows(starts, np.rint(np.linspace(0, span - 1, n_frames)).astype(np.int64))


@torch.no_grad()
def encode_targets(extractor, target: str, split: SplitFrames, rows: np.ndarray, device: torch.device) -> np.ndarray:
    out = []
    for i in tqdm(range(0, len(rows), ENCODE_BATCH), desc=f"latents ({target})", leave=False):
        clip = to_tensor(split.frames[rows[i : i + ENCODE_BATCH]]).movedim(1, 2).to(device)  # (B, 3, f, H, W)
        out.append(TARGETS[target].latent(extractor, extractor.encode(clip)).float().cpu().numpy())
    return np.concatenate(out)


def node(consumer: str) -> str:
    """The pipeline node of ``consumer``'s latents (its input named ``latents``)."""
    return f"{NAME}/{consumer}"


def config_slice(cfg: DictConfig, consumer: ModuleType) -> dict:
    return {"split": consumer.LATENT_SPLIT, "target": cfg.pretrain.target, "span": consumer.latent_span(cfg),
            "n_frames": cfg.lme.clip_len, "windows": consumer.window_geometry(cfg)}


def build(ctx: StageContext, out: Path, consumer: ModuleType) -> dict:
    spec = config_slice(ctx.cfg, consumer)
    split = load_split(ctx.input_path("data") / spec["split"])
    rows = window_rows(split, consumer.windows(ctx.cfg, split), spec["span"], spec["n_frames"])
    extractor = load_extractor(ctx.input_path("lme"), ctx.device)
    raw = encode_targets(extractor, spec["target"], split, rows, ctx.device)
    mean, std = raw.mean(0), raw.std(0) + 1e-6
    np.savez(out / "latents.npz", latents=((raw - mean) / std).astype(np.float32), mean=mean, std=std)
    return {"windows": len(raw), "dim": raw.shape[1]}


def stage_for(consumer: ModuleType) -> Stage:
    """The latents stage that feeds ``consumer`` (enabled when it regresses a latent)."""
    return Stage(NAME, lambda cfg: ["data", "lme"], partial(config_slice, consumer=consumer),
                 partial(build, consumer=consumer), VERSION, enabled=consumer.uses_latent, feeds_next=True)
