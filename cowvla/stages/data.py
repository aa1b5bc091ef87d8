"""Stage ``data``: generate the built-in benchmark's splits in LeRobot v3.0 format.

Splits (paper setting): ``video`` — action-free expert episodes of every task plus extra play
tasks (extractor and pre-training); ``demos`` — a few action-labelled demos per task with
DART-style perturbations (co-fine-tuning); ``generic`` — non-robot moving shapes (extractor
adaptation, Table 5). Also trains the instruction tokenizer on the splits' instructions.

    cowvla data generate preset=smoke
"""

from __future__ import annotations

import shutil
from pathlib import Path

from omegaconf import DictConfig

from cowvla.data.lerobot import write_dataset
from cowvla.envs.tabletop import collect_episodes, generic_videos, play_tasks, suite_tasks
from cowvla.stages.base import StageContext, plain
from cowvla.tokenizers.text import TextTokenizer

SPLITS = ("video", "demos", "generic")
TEXT_TOKENIZER_DIR = "text_tokenizer"


def split_seed(benchmark_seed: int, split: str) -> int:
    """The collection seed of a split; distinct per split so demos never replay a video episode."""
    return benchmark_seed * 1000 + {"video": 1, "play": 2, "demos": 3, "generic": 4}[split]


def config_slice(cfg: DictConfig) -> dict:
    return {"benchmark": plain(cfg.benchmark), "text": plain(cfg.tokenizer.text)}


def build(ctx: StageContext, out: Path) -> dict:
    bench = ctx.cfg.benchmark
    tasks = suite_tasks(list(bench.suites), plain(bench.task_indices))
    video = collect_episodes(tasks, bench.video_episodes_per_task, seed=split_seed(bench.seed, "video"),
                             image_size=bench.image_size, clutter=bench.clutter)
    video += collect_episodes(play_tasks(), bench.play_episodes_per_task, seed=split_seed(bench.seed, "play"),
                              image_size=bench.image_size, clutter=bench.clutter)
    for episode in video:
        episode.actions = None  # action-free video, as in the paper's pre-training data
    demos = collect_episodes(tasks, bench.demos_per_task, seed=split_seed(bench.seed, "demos"),
                             image_size=bench.image_size, perturb_prob=bench.perturb_prob, clutter=bench.clutter)
    generic = generic_videos(bench.generic_videos, bench.generic_frames, bench.image_size, seed=split_seed(bench.seed, "generic"))
    metrics = {}
    for name, episodes in zip(SPLITS, (video, demos, generic)):
        shutil.rmtree(out / name, ignore_errors=True)  # what a killed or disk-full earlier attempt left
        write_dataset(out / name, episodes, fps=bench.fps)
        metrics[f"{name}/episodes"] = len(episodes)
        metrics[f"{name}/frames"] = sum(e.length for e in episodes)
    metrics["demos/expert_success"] = sum(e.success for e in demos) / max(1, len(demos))
    instructions = sorted({e.instruction for e in video + demos} | {p for t in tasks for p in t.paraphrases})
    text = TextTokenizer.fit(instructions, vocab_size=ctx.cfg.tokenizer.text.vocab_size)
    text.save(out / TEXT_TOKENIZER_DIR)
    metrics["text/vocab_size"] = text.vocab_size
    return metrics
