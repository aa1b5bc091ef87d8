"""What the pre-training and co-fine-tuning stages share: the vocabulary, the decoder, text ids.

The vocabulary layout is derived from the config (reserved sizes, not fitted ones), so
pre-training does not depend on the FAST tokenizer's fit — an l_a sweep shares one pre-training.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from cowvla.data.frames import SplitFrames, to_tensor
from cowvla.models.vla.config import VLAConfig
from cowvla.models.vq.config import VQConfig
from cowvla.models.vla.decoder import VLADecoder
from cowvla.models.vla.sequences import Sequence, collate
from cowvla.stages.base import MODEL_DIR, plain
from cowvla.stages.data import TEXT_TOKENIZER_DIR
from cowvla.stages.lam import NONE
from cowvla.tokenizers.text import TextIds, TextTokenizer
from cowvla.tokenizers.vocab import VocabLayout
from cowvla.training import sharding
from cowvla.training.batches import Draw
from cowvla.training.loop import TrainResult, train

VLA_META = "vla.json"


def layout_for(cfg: DictConfig) -> VocabLayout:
    lam_codes = cfg.model[cfg.lam.kind].codebook_size if cfg.lam.kind != NONE else 0
    return VocabLayout(
        text_size=cfg.tokenizer.text.vocab_size,
        visual_size=cfg.model.vq.codebook_size,
        action_size=cfg.tokenizer.fast.vocab_size,
        latent_action_size=lam_codes,
    )


def build_decoder(cfg: DictConfig, layout: VocabLayout, latent_dim: int, latent_weight: float,
                  group_weights: dict[str, float], chunk_dim: int = 0, chunk_weight: float = 0.0) -> VLADecoder:
    config = VLAConfig(**{**plain(cfg.model.vla), "latent_dim": max(1, latent_dim),
                          "latent_weight": latent_weight, "group_weights": group_weights,
                          "image_tokens": VQConfig(**plain(cfg.model.vq)).tokens_per_image,
                          "chunk_dim": chunk_dim, "chunk_weight": chunk_weight})
    model = VLADecoder(config, layout)
    # How attention is computed, not what: perf.* never enters an artifact key.
    model.lm.set_attn_implementation(cfg.perf.attention)
    if cfg.perf.compile:  # every layer runs the same code: one graph, any sequence length (dynamic)
        for layer in sharding.transformer_layers(model):
            layer.compile(dynamic=True)
    return model


def save_decoder(model: VLADecoder, out: Path, meta: dict) -> None:
    """The decoder (``model/``) and what a later stage needs to know about its training (``vla.json``).

    A decoder sharded by ``perf.shard=fsdp2`` is gathered first (every rank calls this; rank 0's
    copy is the artifact), so the files are the same as one process writes."""
    model.save_pretrained(out / MODEL_DIR, sharding.full_state_dict(model) if sharding.is_sharded(model) else None)
    (out / VLA_META).write_text(json.dumps(meta, indent=2))


def load_decoder(artifact_dir: Path, device: torch.device | str = "cpu") -> tuple[VLADecoder, dict]:
    """The decoder of a ``pretrain`` or ``finetune`` artifact, and its ``vla.json``."""
    meta = json.loads((artifact_dir / VLA_META).read_text())
    return VLADecoder.from_pretrained(artifact_dir / MODEL_DIR, device), meta


def text_ids(data_dir: Path) -> TextIds:
    """Instruction → ids with the instruction tokenizer of a ``data`` artifact."""
    return TextIds(TextTokenizer.load(data_dir / TEXT_TOKENIZER_DIR))


@dataclass
class VLASetup:
    """What a VLA stage trains, before training: built by the stage, timed by `cowvla bench train`.

    Parameters:
        model: the decoder (its weights loaded from ``pretrain`` where the stage starts there).
        sequences: every training sequence of the stage.
        make_batch: ``draw -> batch`` for the training loop (see `batch_maker`).
        optim: the stage's optimisation config (``pretrain.optim`` / ``finetune.optim``).
        desc: the stage name shown on the progress bar.
    """

    model: VLADecoder
    sequences: list[Sequence]
    make_batch: Callable[[Draw], dict]
    optim: Any
    desc: str


def train_setup(ctx, setup: VLASetup, out: Path, on_checkpoint=None) -> TrainResult:
    """The training loop on a stage's setup, on this stage's ranks and with the run's perf switches."""
    if ctx.cfg.perf.shard == "fsdp2" and not ctx.world.distributed:
        print(f"[{setup.desc}] perf.shard=fsdp2: one process, nothing to shard across; training unsharded "
              "(start it with torchrun --nproc_per_node=K to shard)", file=sys.stderr)
    return train(VLATraining(setup.model), setup.make_batch, len(setup.sequences), setup.optim, out, ctx.tracker,
                 seed=ctx.cfg.seed, perf=ctx.cfg.perf, device=ctx.device, desc=setup.desc,
                 on_checkpoint=on_checkpoint, world=ctx.world)


class VLATraining(torch.nn.Module):
    """The decoder in the training loop's contract."""

    def __init__(self, model: VLADecoder):
        super().__init__()
        self.model = model

    def training_losses(self, batch, step):
        out = self.model(batch)
        return out.loss, out.metrics


def training_metrics(sequences: list[Sequence], model: VLADecoder, result, batch_size: int) -> dict:
    """The artifact metrics both VLA stages report (they feed the efficiency chart and the
    training budgets `cowvla train` prints)."""
    return {
        "samples": len(sequences),
        "steps": result.steps,
        "samples_seen": result.steps * batch_size,
        "mean_sequence_length": float(np.mean([len(s) for s in sequences])),
        "parameters": model.num_parameters(),
        "tokens_per_s": result.tokens_per_s,
        "samples_per_s": result.samples_per_s,
        "peak_memory_gb": result.peak_memory_gb,
        "train_seconds": result.total_seconds,
        **{f"final/{k}": v for k, v in result.final_metrics.items()},
    }


def batch_maker(sequences: list[Sequence], layout: VocabLayout, latents: np.ndarray | None,
                observed: "ObservedImages | None" = None, chunks: np.ndarray | None = None):
    """``make_batch(draw)`` for the training loop: collate the drawn sequences (+ targets,
    + the pixels of their observed images when the decoder reads them, + each sequence's
    continuous chunks ``chunks (M, N, l_a·A)`` for the chunk head)."""

    def make_batch(draw: Draw):
        chosen = [sequences[i] for i in draw.indices]
        targets = [latents[i] for i in draw.indices] if latents is not None else None
        batch = collate(chosen, layout, targets)
        batch["num_tokens"] = int(batch["attention_mask"].sum())
        if observed is not None:
            batch["images"] = observed(draw.indices, draw.passes)
        if chunks is not None:
            batch["chunk_target"] = torch.from_numpy(chunks[draw.indices])
        return batch

    return make_batch


class ObservedImages:
    """The pixels of each sequence's observed images, for ``model.vla.visual_features=conv``.

    Parameters:
        frames: ``(N, H, W, 3)`` uint8, a split's frames, or ``(N, V, H, W, 3)`` with V camera views.
        rows: ``(M, K)`` frame rows of sequence m's first K keyframes (the ones the decoder sees).
        shift: with ``s > 0``, the images of each sequence are translated together by a random
            offset of up to ``s`` pixels on each axis (edge pixels repeated), as `pixel_bc`'s
            are; the VQ ids stay those of the unshifted frame. The offset is a function of
            ``seed``, the sequence's index and the pass over the dataset it is drawn in: fresh
            on every pass, and what one uninterrupted process draws in a resumed run and on
            the ranks of a distributed one.
    """

    def __init__(self, frames: np.ndarray, rows: np.ndarray, shift: int = 0, seed: int = 0):
        self.frames, self.rows = frames, np.asarray(rows, dtype=np.int64)
        self.shift, self.seed = shift, seed

    def __call__(self, indices, passes) -> torch.Tensor:
        """The images of sequences ``indices``, drawn in ``passes`` (each one's pass over the dataset)."""
        indices = np.asarray(indices)
        images = self.frames[self.rows[indices]]  # (B, K, [V,] H, W, 3)
        if images.ndim == 6:  # one image per view, keyframe after keyframe, as the sequence lists them
            images = images.reshape(images.shape[0], -1, *images.shape[3:])
        images = to_tensor(images)  # (B, K·V, 3, H, W)
        return self._translate(images, indices, np.asarray(passes)) if self.shift else images

    def _translate(self, images: torch.Tensor, indices: np.ndarray, passes: np.ndarray) -> torch.Tensor:
        s, (B, K, C, H, W) = self.shift, images.shape
        padded = torch.nn.functional.pad(images.flatten(0, 1), (s, s, s, s), mode="replicate")
        padded = padded.view(B, K, C, H + 2 * s, W + 2 * s)
        offsets = [np.random.default_rng([self.seed, i, p]).integers(0, 2 * s + 1, size=2).tolist()
                   for i, p in zip(indices.tolist(), passes.tolist())]
        return torch.stack([padded[b, :, :, dy:dy + H, dx:dx + W] for b, (dx, dy) in enumerate(offsets)])


def observed_images(cfg: DictConfig, split: SplitFrames, rows: np.ndarray, views: tuple[str, ...] = (),
                    shift: int = 0) -> ObservedImages | None:
    """The observed images of a stage's sequences when the decoder reads pixels, else None;
    ``views``: further camera views of every keyframe; ``shift``: see `ObservedImages`."""
    if cfg.model.vla.get("visual_features", "none") == "none":
        return None
    frames = np.stack([split.frames, *(split.view(v) for v in views)], axis=1) if views else split.frames
    return ObservedImages(frames, rows, shift=shift, seed=cfg.seed)
