"""Stage ``data``: the benchmark's training splits in LeRobot v3.0 format, and the text tokenizer.

Splits (paper setting): ``video`` — action-free episodes (extractor and pre-training);
``demos`` — action-labelled demos (co-fine-tuning); ``generic`` — non-robot moving shapes
(extractor adaptation, Table 5). Where they come from is the benchmark's business
(`Benchmark.training_data`): the tabletop world generates them, LIBERO reads an imported
dataset (``data.source``). Also trains the instruction tokenizer on the splits' instructions.

    cowvla data generate preset=smoke
"""

from __future__ import annotations

import hashlib
import shutil
from pathlib import Path

from omegaconf import DictConfig

from cowvla.benchmarks import get_benchmark
from cowvla.benchmarks.tabletop import split_seed
from cowvla.data.lerobot import INFO_PATH, write_dataset
from cowvla.stages.base import StageContext, plain
from cowvla.tokenizers.text import TextTokenizer

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)

SPLITS = ("video", "demos", "generic")
TEXT_TOKENIZER_DIR = "text_tokenizer"

__all__ = ["SPLITS", "TEXT_TOKENIZER_DIR", "build", "config_slice", "split_seed"]


def config_slice(cfg: DictConfig) -> dict:
    out = {"benchmark": plain(cfg.benchmark), "text": plain(cfg.tokenizer.text)}
    if cfg.data.source is not None:  # an imported dataset: its own description, not where it lies, is the key
        info = Path(cfg.data.source) / INFO_PATH
        out["source"] = hashlib.sha256(info.read_bytes()).hexdigest() if info.is_file() else str(cfg.data.source)
    return out


def build(ctx: StageContext, out: Path) -> dict:
    data = get_benchmark(ctx.cfg.benchmark).training_data(ctx.cfg)
    metrics = {}
    for name in SPLITS:
        episodes = data.splits[name]
        shutil.rmtree(out / name, ignore_errors=True)  # what a killed or disk-full earlier attempt left
        write_dataset(out / name, episodes, fps=data.fps, robot_type=data.robot_type, state_names=data.state_names)
        metrics[f"{name}/episodes"] = len(episodes)
        metrics[f"{name}/frames"] = sum(e.length for e in episodes)
    metrics.update(data.metrics)
    text = TextTokenizer.fit(data.instructions, vocab_size=ctx.cfg.tokenizer.text.vocab_size)
    text.save(out / TEXT_TOKENIZER_DIR)
    metrics["text/vocab_size"] = text.vocab_size
    return metrics
