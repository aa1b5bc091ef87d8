"""Stage ``lme``: train the latent motion extractor (VidTwin-style, or the Wan 2.1 VAE baseline).

Trains on clips of ``lme.clip_len`` (f) consecutive frames of the robot ``video`` split. With
``lme.generic_steps > 0`` it first trains on the non-robot ``generic`` split and keeps that
checkpoint too (``generic_model/``), then adapts on robot video: the two ends of the paper's
Table 5. The generic phase's training state lives in the scratch folder, outside the artifact.
Reports PSNR/SSIM of reconstructions of held-out robot clips, how much swapping each latent
changes them, and (VidTwin) how well linear probes read the end effector's displacement from
z_m and from z_s of demo clips (`cowvla.metrics.motion_probe`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from cowvla.artifacts import SCRATCH_DIR
from cowvla.data.frames import SplitFrames, load_split, to_tensor
from cowvla.data.lerobot import LeRobotDataset
from cowvla.data.samplers import window_starts
from cowvla.metrics.image import psnr, ssim
from cowvla.metrics.motion_probe import motion_probes
from cowvla.models.lme.config import LMEConfig, VAELossConfig, WanConfig
from cowvla.models.lme.losses import VAELoss
from cowvla.models.lme.vidtwin import LatentMotionExtractor
from cowvla.models.lme.wan import WanVAE
from cowvla.models.pretrained import load_pretrained
from cowvla.stages.base import MODEL_DIR, MODEL_FILES, StageContext, plain
from cowvla.training.loop import Adversary, train

VERSION = 2  # of what this stage computes: bump it when that changes (it enters the artifact key)

CLIP = "clip"  # batch key: (B, 3, f, H, W) in [-1, 1]
GENERIC_MODEL_DIR = "generic_model"  # the extractor after the generic-video phase


def config_slice(cfg: DictConfig) -> dict:
    kind = cfg.lme.kind
    return {"lme": plain(cfg.lme), "model": plain(cfg.model[kind]), "loss": plain(cfg.model.vae_loss), "seed": cfg.seed,
            "files": MODEL_FILES}


@dataclass(frozen=True)
class Extractor:
    """One ``lme.kind``: its model and config classes (sized by ``model.<kind>``), and the size
    of the latent pre-training regresses, from its config."""

    model: type
    config: type
    latent_dim: Callable[[Any], int]


EXTRACTORS: dict[str, Extractor] = {
    "vidtwin": Extractor(LatentMotionExtractor, LMEConfig, lambda config: config.motion_dim),
    "wan": Extractor(WanVAE, WanConfig, lambda config: config.latent_dim),
}


def build_extractor(cfg: DictConfig) -> torch.nn.Module:
    entry = EXTRACTORS[cfg.lme.kind]
    return entry.model(entry.config(**plain(cfg.model[cfg.lme.kind])))


def load_extractor(artifact_dir: Path, device: torch.device | str = "cpu") -> torch.nn.Module:
    """The extractor of an ``lme`` artifact (either kind)."""
    return load_pretrained(artifact_dir / MODEL_DIR, device)


class VAETraining(torch.nn.Module):
    """The extractor with its VAE loss, in the training loop's contract.

    The generator step keeps its output so the discriminator step can reuse the reconstruction
    instead of decoding the clip a second time.
    """

    def __init__(self, extractor: torch.nn.Module, loss: VAELoss):
        super().__init__()
        self.extractor, self.loss = extractor, loss
        self._last = None

    def training_losses(self, batch, step):
        clip = batch[CLIP]
        out = self.extractor(clip)
        self._last = (clip, out)
        return self.loss.generator_loss(clip, out, step, self.extractor.last_layer())

    def discriminator_losses(self, batch, step):
        if not self.loss.gan_active(step):
            return None
        clip, out = self._last
        return self.loss.discriminator_loss(clip, out, step)


def clip_starts(split: SplitFrames, span: int) -> np.ndarray:
    """``(M, 2)`` (episode, t) of every window of ``span`` consecutive frames inside one episode."""
    return window_starts(split.lengths, split.lengths - span)


def _train_on(training: VAETraining, split: SplitFrames, starts: np.ndarray, f: int, stride: int, optim,
              work: Path, ctx: StageContext, desc: str, disc_lr: float):
    steps = np.arange(f) * stride

    def make_batch(draw):
        rows = split.rows(starts[draw.indices], steps)  # (B, f) flat frame indices
        return {CLIP: to_tensor(split.frames[rows]).movedim(1, 2)}  # (B, f, 3, H, W) -> (B, 3, f, H, W)

    adversary = (Adversary(training.loss.discriminator, training.discriminator_losses, disc_lr)
                 if training.loss.discriminator is not None else None)
    return train(training, make_batch, len(starts), optim, work, ctx.tracker, seed=ctx.cfg.seed, perf=ctx.cfg.perf,
                 device=ctx.device, adversary=adversary, desc=desc)


def build(ctx: StageContext, out: Path) -> dict:
    cfg = ctx.cfg
    f, stride = cfg.lme.clip_len, cfg.lme.clip_stride
    span = (f - 1) * stride + 1
    extractor = build_extractor(cfg)
    training = VAETraining(extractor, VAELoss(VAELossConfig(**plain(cfg.model.vae_loss))))
    metrics: dict[str, float] = {}
    if cfg.lme.generic_steps > 0:
        generic = load_split(ctx.input_path("data") / "generic")
        generic_optim = {**plain(cfg.lme.optim), "steps": cfg.lme.generic_steps}
        _train_on(training, generic, clip_starts(generic, span), f, stride, DictConfig(generic_optim),
                  out / SCRATCH_DIR / "generic", ctx, "lme generic", cfg.lme.disc_lr)
        extractor.save_pretrained(out / GENERIC_MODEL_DIR)
    video = load_split(ctx.input_path("data") / "video")
    starts = clip_starts(video, span)
    rng = np.random.default_rng(cfg.seed)
    holdout_episodes = set(rng.choice(video.dataset.num_episodes, size=min(8, video.dataset.num_episodes), replace=False).tolist())
    is_holdout = np.isin(starts[:, 0], list(holdout_episodes))
    train_starts, held_starts = starts[~is_holdout], starts[is_holdout]
    if len(train_starts) == 0:
        train_starts = starts
    result = _train_on(training, video, train_starts, f, stride, cfg.lme.optim, out, ctx, "lme", cfg.lme.disc_lr)
    extractor.eval()
    held = rng.choice(held_starts if len(held_starts) else starts, size=cfg.lme.holdout_clips)
    rows = video.rows(held, np.arange(f) * stride)
    with torch.no_grad():
        clip = to_tensor(video.frames[rows]).movedim(1, 2).to(ctx.device)
        recon = extractor(clip).recon.clamp(-1, 1)
        frames_true, frames_recon = clip.movedim(2, 1).flatten(0, 1), recon.movedim(2, 1).flatten(0, 1)
        metrics["holdout_psnr"] = float(psnr(frames_recon, frames_true, data_range=2.0).mean())
        metrics["holdout_ssim"] = float(ssim((frames_recon + 1) / 2, (frames_true + 1) / 2).mean())
        if cfg.lme.kind == "vidtwin" and len(clip) > 1:
            effects = extractor.swap_effects(clip)
            metrics.update(holdout_structure_effect=effects["structure"], holdout_motion_effect=effects["motion"])
    if cfg.lme.kind == "vidtwin" and cfg.lme.probe_clips > 0:
        demos = LeRobotDataset(ctx.input_path("data") / "demos")
        metrics.update(motion_probes(extractor, demos, np.arange(f) * stride, cfg.lme.probe_clips, cfg.seed, ctx.device))
    metrics["train_samples_per_s"] = result.samples_per_s
    metrics["latent_dim"] = EXTRACTORS[cfg.lme.kind].latent_dim(extractor.config)
    extractor.save_pretrained(out / MODEL_DIR)
    return metrics

