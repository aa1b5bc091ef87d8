"""What the pre-training and co-fine-tuning stages share: the vocabulary, the decoder, text ids.

The vocabulary layout is derived from the config (reserved sizes, not fitted ones), so
pre-training does not depend on the FAST tokenizer's fit — an l_a sweep shares one pre-training.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig

from cowvla.models.vla.config import VLAConfig
from cowvla.models.vq.config import VQConfig
from cowvla.models.vla.decoder import VLADecoder
from cowvla.models.vla.sequences import Sequence, collate
from cowvla.stages.base import plain
from cowvla.stages.frames import to_tensor
from cowvla.tokenizers.text import TextTokenizer
from cowvla.tokenizers.vocab import VocabLayout

TEXT_TOKENIZER_DIR = "text_tokenizer"


def layout_for(cfg: DictConfig) -> VocabLayout:
    lam_codes = cfg.model[cfg.lam.kind].codebook_size if cfg.lam.kind != "none" else 0
    return VocabLayout(
        text_size=cfg.tokenizer.text.vocab_size,
        visual_size=cfg.model.vq.codebook_size,
        action_size=cfg.tokenizer.fast.vocab_size,
        latent_action_size=lam_codes,
    )


def build_decoder(cfg: DictConfig, layout: VocabLayout, latent_dim: int, latent_weight: float,
                  group_weights: dict[str, float]) -> VLADecoder:
    vq = VQConfig(**plain(cfg.model.vq))
    config = VLAConfig(**{**plain(cfg.model.vla), "latent_dim": max(1, latent_dim),
                          "latent_weight": latent_weight, "group_weights": group_weights,
                          "image_tokens": vq.tokens_per_image, "image_size": vq.image_size})
    return VLADecoder(config, layout)


def save_decoder(model: VLADecoder, out: Path, extra: dict | None = None) -> None:
    torch.save(model.state_dict(), out / "model.pt")
    meta = {"config": asdict(model.config), "layout": model.layout.to_dict(), **(extra or {})}
    (out / "vla.json").write_text(json.dumps(meta, indent=2, default=str))


def load_decoder(artifact_dir: Path, device: torch.device | str = "cpu") -> tuple[VLADecoder, dict]:
    meta = json.loads((artifact_dir / "vla.json").read_text())
    model = VLADecoder(VLAConfig(**meta["config"]), VocabLayout.from_dict(meta["layout"]))
    model.load_state_dict(torch.load(artifact_dir / "model.pt", map_location="cpu"))
    return model.to(device).eval(), meta


class TextIds:
    """Instruction → text-tokenizer ids, memoised (a split has few distinct instructions)."""

    def __init__(self, data_dir: Path):
        self.tokenizer = TextTokenizer.load(data_dir / TEXT_TOKENIZER_DIR)
        self._cache: dict[str, list[int]] = {}

    def __call__(self, instruction: str) -> list[int]:
        if instruction not in self._cache:
            self._cache[instruction] = self.tokenizer.encode(instruction)
        return self._cache[instruction]


class VLATraining(torch.nn.Module):
    """The decoder in the training loop's contract."""

    def __init__(self, model: VLADecoder):
        super().__init__()
        self.model = model

    def training_losses(self, batch, step):
        out = self.model(batch)
        return out.loss, out.metrics


def training_metrics(sequences: list[Sequence], model: VLADecoder, result) -> dict:
    """The artifact metrics both VLA stages report (they feed the efficiency chart)."""
    return {
        "samples": len(sequences),
        "mean_sequence_length": float(np.mean([len(s) for s in sequences])),
        "parameters": model.num_parameters(),
        "tokens_per_s": result.tokens_per_s,
        "samples_per_s": result.samples_per_s,
        "peak_memory_gb": result.peak_memory_gb,
        "train_seconds": result.seconds,
        **{f"final/{k}": v for k, v in result.final_metrics.items()},
    }


def batch_maker(sequences: list[Sequence], layout: VocabLayout, latents: np.ndarray | None,
                observed: "ObservedImages | None" = None):
    """``make_batch(indices)`` for the training loop: collate the chosen sequences (+ targets,
    + the pixels of their observed images when the decoder reads them)."""

    def make_batch(indices):
        chosen = [sequences[i] for i in indices]
        targets = [latents[i] for i in indices] if latents is not None else None
        batch = collate(chosen, layout, targets)
        batch["num_tokens"] = int(batch["attention_mask"].sum())
        if observed is not None:
            batch["images"] = observed(indices)
        return batch

    return make_batch


class ObservedImages:
    """The pixels of each sequence's observed images, for ``visual_features="conv"``.

    Parameters:
        frames: ``(N, H, W, 3)`` uint8, a split's frames.
        rows: ``(M, K)`` frame rows of sequence m's first K images (the ones the decoder sees).
    """

    def __init__(self, frames: np.ndarray, rows: np.ndarray):
        self.frames, self.rows = frames, np.asarray(rows, dtype=np.int64)

    def __call__(self, indices) -> torch.Tensor:
        return to_tensor(self.frames[self.rows[np.asarray(indices)]])  # (B, K, 3, H, W)


def reads_pixels(cfg: DictConfig) -> bool:
    return cfg.model.vla.get("visual_features", "none") != "none"
