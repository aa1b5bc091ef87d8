"""Stage ``eval``: closed-loop success on the fixed initial states of every suite.

Policies (``eval.policy``): ``checkpoint`` — the variant's co-fine-tuned decoder (or a
finetune artifact given as ``eval.checkpoint``); ``scripted`` — the expert; ``random``;
``replay`` — a recorded demo of the same task from another initial state, open loop;
``expert_chunks`` — the noise-free expert's chunks of ``finetune.chunk_len`` steps sent
through the run's FAST tokenizer and executed open loop (the action interface's ceiling).
Writes ``summary.json`` (per task, per suite, average; counts and Wilson 95% intervals),
``episodes.csv``, ``table.txt`` and a few rollout videos, and logs them to W&B.
``eval.initial_states=demos`` starts every episode from a demo's own initial state instead
(seen in training), so the gap to the held-out states separates fitting from generalising.
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from cowvla.artifacts import Artifact
from cowvla.data.lerobot import LeRobotDataset
from cowvla.evaluation import ExpertChunkPolicy, RandomPolicy, ReplayPolicy, ScriptedPolicy, evaluate
from cowvla.stages.base import StageContext, plain
from cowvla.stages.fast import TOKENIZER_DIR
from cowvla.tokenizers.fast import FastTokenizer


def inputs(cfg: DictConfig) -> list[str]:
    policy = cfg.eval.policy
    if policy == "checkpoint" and cfg.eval.checkpoint is None:
        return ["finetune"]
    needs = []
    if policy == "replay" or cfg.eval.initial_states == "demos":
        needs.append("data")
    if policy == "expert_chunks":
        needs.append("fast")
    return needs


def checkpoint(cfg: DictConfig) -> Artifact:
    """The finetune artifact ``eval.checkpoint`` names (wherever its store now lies)."""
    return Artifact.at(cfg.eval.checkpoint, "finetune", "eval.checkpoint")


def config_slice(cfg: DictConfig) -> dict:
    out = {"eval": plain(cfg.eval), "image_size": cfg.benchmark.image_size, "seed": cfg.seed}
    if cfg.eval.policy == "checkpoint" and cfg.eval.checkpoint is not None:
        out["eval"] = {**out["eval"], "checkpoint": None}  # the artifact's key, not its path, identifies it
        out["checkpoint_key"] = checkpoint(cfg).key
    return out


def make_policy(ctx: StageContext):
    ev = ctx.cfg.eval
    if ev.policy == "scripted":
        return ScriptedPolicy(seed=ctx.cfg.seed)
    if ev.policy == "expert_chunks":
        fast = FastTokenizer.load(ctx.input_path("fast") / TOKENIZER_DIR)
        return ExpertChunkPolicy(fast, ctx.cfg.finetune.chunk_len, seed=ctx.cfg.seed)
    if ev.policy == "random":
        return RandomPolicy(seed=ctx.cfg.seed)
    if ev.policy == "replay":
        demos = LeRobotDataset(ctx.input_path("data") / "demos")
        return ReplayPolicy([demos.episode(i) for i in range(demos.num_episodes)])
    from cowvla.stages.finetune import load_policy

    finetune = checkpoint(ctx.cfg) if ev.checkpoint is not None else ctx.inputs["finetune"]
    return load_policy(finetune, ctx.device, temperature=ev.temperature, seed=ctx.cfg.seed)


def build(ctx: StageContext, out: Path) -> dict:
    ev = ctx.cfg.eval
    policy = make_policy(ctx)
    initial_states = None
    if ev.initial_states == "demos":
        initial_states = LeRobotDataset(ctx.input_path("data") / "demos").seeds_by_task()
    result = evaluate(policy, list(ev.suites), ev.episodes_per_task, ctx.cfg.benchmark.image_size, ev.batch_size,
                      video_dir=out / "videos", n_videos=ev.n_videos, initial_states=initial_states)
    summary = result.summary()
    if hasattr(policy, "decode_stats"):
        summary["decoding"] = policy.decode_stats
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    frame = result.to_frame()
    frame.to_csv(out / "episodes.csv", index=False)
    table = result.format_table()
    (out / "table.txt").write_text(f"policy={ev.policy}\n{table}\n")
    if ctx.tracker is not None:
        ctx.tracker.log_table("eval_episodes", frame)
        for video in sorted((out / "videos").glob("*.mp4")):
            ctx.tracker.log_media(f"rollout/{video.stem}", video)
    metrics = {f"success/{suite}": r["success"] for suite, r in summary["suites"].items()}
    metrics.update({"success/average": summary["average"]["success"], "episodes": summary["average"]["n"],
                    "ci_low/average": summary["average"]["ci_low"], "ci_high/average": summary["average"]["ci_high"]})
    if "decoding" in summary:
        metrics["decoding/repair_rate"] = summary["decoding"]["repair_rate"]
    return metrics
