"""Stage ``vq``: train the VQGAN-style visual tokenizer and cache the code ids of every frame.

Outputs: ``model/`` (the tokenizer, ``VisualTokenizer.save_pretrained``), ``tokens/<split>.npy`` — ``(N, t)``
code ids for every frame of the ``video`` and ``demos`` splits in dataset order, so training
stages read ids and never re-encode pixels. A dataset with further camera views (LIBERO's wrist
camera) trains the one tokenizer on the frames of every view and caches each view's ids as
``tokens/<split>.<view>.npy``, row for row with the main view's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tqdm import tqdm

from cowvla.data.frames import load_split, to_tensor
from cowvla.metrics.image import psnr
from cowvla.models.vq.config import VQConfig
from cowvla.models.vq.losses import codebook_usage
from cowvla.models.vq.model import IMAGES, VisualTokenizer
from cowvla.stages.base import MODEL_DIR, MODEL_FILES, StageContext, plain
from cowvla.training.loop import train

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)

CACHED_SPLITS = ("video", "demos")
ENCODE_BATCH = 256


def config_slice(cfg: DictConfig) -> dict:
    return {"train": plain(cfg.tokenizer.vq), "model": plain(cfg.model.vq), "seed": cfg.seed, "files": MODEL_FILES}


def model_config(cfg: DictConfig) -> VQConfig:
    return VQConfig(**plain(cfg.model.vq))


def load_tokenizer(artifact_dir: Path, device: torch.device | str = "cpu") -> VisualTokenizer:
    """The visual tokenizer of a ``vq`` artifact."""
    return VisualTokenizer.from_pretrained(artifact_dir / MODEL_DIR, device)


def load_tokens(artifact_dir: Path, split: str, view: str | None = None) -> np.ndarray:
    """``(N, t)`` cached ids of a split's main frames, or of a further camera ``view``."""
    return np.load(artifact_dir / "tokens" / (f"{split}.npy" if view is None else f"{split}.{view}.npy"), mmap_mode="r")


@torch.no_grad()
def encode_frames(model: VisualTokenizer, frames: np.ndarray, device: torch.device, desc: str = "vq encode") -> np.ndarray:
    out = np.empty((len(frames), model.tokens_per_image), dtype=np.int32)
    for start in tqdm(range(0, len(frames), ENCODE_BATCH), desc=desc, leave=False):
        batch = to_tensor(frames[start : start + ENCODE_BATCH]).to(device)
        out[start : start + len(batch)] = model.encode_ids(batch).cpu().numpy()
    return out


def build(ctx: StageContext, out: Path) -> dict:
    cfg, train_cfg = ctx.cfg, ctx.cfg.tokenizer.vq
    data_dir = ctx.input_path("data")
    splits = {name: load_split(data_dir / name) for name in CACHED_SPLITS}
    views = {name: split.dataset.view_names for name, split in splits.items()}
    pool = np.concatenate([splits[name].frames for name in CACHED_SPLITS]
                          + [splits[name].view(v) for name in CACHED_SPLITS for v in views[name]])
    rng = np.random.default_rng(cfg.seed)
    order = rng.permutation(len(pool))
    holdout = pool[order[: train_cfg.holdout_frames]]
    train_frames = pool[order[train_cfg.holdout_frames :][: train_cfg.max_train_frames]]

    model = VisualTokenizer(model_config(cfg))
    result = train(
        model, lambda draw: {IMAGES: to_tensor(train_frames[draw.indices])}, len(train_frames), train_cfg.optim,
        out, ctx.tracker, seed=cfg.seed, perf=cfg.perf, device=ctx.device, desc="vq",
    )
    model.eval()
    with torch.no_grad():
        x = to_tensor(holdout).to(ctx.device)
        ids = model.encode_ids(x)
        recon = model.decode_ids(ids).clamp(-1, 1)
    metrics = {
        "holdout_psnr": float(psnr(recon, x, data_range=2.0).mean()),
        **{f"holdout_{k}": v for k, v in codebook_usage(ids, model.codebook_size).items()},
        "tokens_per_image": model.tokens_per_image,
        "train_samples_per_s": result.samples_per_s,
    }
    (out / "tokens").mkdir()
    for name, split in splits.items():
        np.save(out / "tokens" / f"{name}.npy", encode_frames(model, split.frames, ctx.device, f"vq encode {name}"))
        for view in views[name]:
            np.save(out / "tokens" / f"{name}.{view}.npy", encode_frames(model, split.view(view), ctx.device, f"vq encode {name}/{view}"))
    model.save_pretrained(out / MODEL_DIR)
    return metrics

