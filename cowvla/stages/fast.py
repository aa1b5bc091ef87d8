"""Stage ``fast``: fit the FAST action tokenizer on the demos' chunks and cache every chunk's ids.

The chunk length is the fine-tuning ``l_a``. The cache holds the ids of the chunk starting at
every step of every demo (steps past the episode end repeat its last action, as in the
co-fine-tuning windows), as a ragged array: ``ids.npy`` (flat) + ``offsets.npy`` (one per frame + 1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from cowvla.data.lerobot import LeRobotDataset
from cowvla.data.samplers import action_chunks, frame_rows, window_starts
from cowvla.stages.base import StageContext, plain
from cowvla.tokenizers.fast import FastTokenizer

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)

TOKENIZER_DIR = "tokenizer"


def config_slice(cfg: DictConfig) -> dict:
    return {"fast": plain(cfg.tokenizer.fast), "chunk_len": cfg.finetune.chunk_len, "seed": cfg.seed}


class ChunkIds:
    """The cached FAST ids of the chunk starting at each flat frame index of the demos."""

    def __init__(self, artifact_dir: Path):
        self.ids = np.load(artifact_dir / "ids.npy")
        self.offsets = np.load(artifact_dir / "offsets.npy")

    def __getitem__(self, frame_index: int) -> np.ndarray:
        return self.ids[self.offsets[frame_index] : self.offsets[frame_index + 1]]


def chunks_at_every_step(dataset: LeRobotDataset, chunk_len: int) -> np.ndarray:
    """``(total_frames, l_a, A)``: the chunk starting at each step, the last action repeated past the end."""
    lengths = dataset.episode_lengths
    actions = np.concatenate([dataset.actions(e) for e in range(len(lengths))])
    return actions[frame_rows(lengths, window_starts(lengths, lengths - 1), np.arange(chunk_len))].astype(np.float32)


def build(ctx: StageContext, out: Path) -> dict:
    fast_cfg, chunk_len = ctx.cfg.tokenizer.fast, ctx.cfg.finetune.chunk_len
    demos = LeRobotDataset(ctx.input_path("data") / "demos")
    chunks = action_chunks(demos, chunk_len)
    order = np.random.default_rng(ctx.cfg.seed).permutation(len(chunks))
    n_holdout = max(1, int(len(chunks) * fast_cfg.holdout_fraction))
    held, fit = chunks[order[:n_holdout]], chunks[order[n_holdout:]]
    stats = demos.stats["action"]
    tokenizer = FastTokenizer.fit(fit, vocab_size=fast_cfg.vocab_size, scale=fast_cfg.scale,
                                  q01=stats["q01"], q99=stats["q99"])
    tokenizer.save(out / TOKENIZER_DIR)
    report = tokenizer.compression_report(held)
    ids = tokenizer.encode(chunks_at_every_step(demos, chunk_len))
    np.save(out / "ids.npy", np.concatenate([np.asarray(x, dtype=np.int32) for x in ids]))
    np.save(out / "offsets.npy", np.concatenate([[0], np.cumsum([len(x) for x in ids])]).astype(np.int64))
    return {
        "vocab_size": tokenizer.vocab_size,
        "raw_values_per_chunk": report.raw_values,
        "holdout_mean_tokens_per_chunk": report.mean_tokens,
        "holdout_compression": report.compression_ratio,
        "holdout_max_abs_error": report.max_abs_error,
    }
