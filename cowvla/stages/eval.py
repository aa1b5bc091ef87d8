"""Stage ``eval``: closed-loop success on the fixed initial states of every suite.

Policies (``eval.policy``, the `POLICIES` registry; a new one is one entry): ``checkpoint`` — the variant's co-fine-tuned decoder (or a
finetune artifact given as ``eval.checkpoint``); ``scripted`` — the expert; ``random``;
``replay`` — a recorded demo of the same task from another initial state, open loop;
``expert_chunks`` — the noise-free expert's chunks of ``finetune.chunk_len`` steps sent
through the run's FAST tokenizer and executed open loop (the action interface's ceiling);
``state_bc`` / ``pixel_bc`` — the reference policies of the learnability ladder (their stages
train them first when their artifacts are missing); ``remote`` — a policy served by ``cowvla serve``
at ``eval.remote`` (``ws://HOST:PORT``), identified in the artifact key by the served artifact's
key and its decoding settings, not by the address.
Writes ``summary.json`` (per task, per suite, average; counts and Wilson 95% intervals),
``episodes.csv``, ``table.txt`` and a few rollout videos, and logs them to W&B.
``eval.initial_states=demos`` starts every episode from a demo's own initial state instead
(seen in training), so the gap to the held-out states separates fitting from generalising;
``eval.initial_states=validation`` uses the validation seeds, disjoint from both, on which any
choice made by looking at success is made.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from cowvla.artifacts import Artifact
from cowvla.benchmarks import get_benchmark
from cowvla.data.lerobot import LeRobotDataset
from cowvla.errors import UserError
from cowvla.evaluation import ExpertChunkPolicy, Policy, RandomPolicy, ReplayPolicy, evaluate
from cowvla.stages.base import StageContext, plain
from cowvla.stages.fast import TOKENIZER_DIR
from cowvla.stages.reference_bc import load_reference_policy
from cowvla.tokenizers.fast import FastTokenizer

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)


def inputs(cfg: DictConfig) -> list[str]:
    needs = POLICIES[cfg.eval.policy].needs(cfg)
    if cfg.eval.initial_states == "demos" and "data" not in needs:
        needs = [*needs, "data"]
    return needs


def checkpoint(cfg: DictConfig) -> Artifact:
    """The finetune artifact ``eval.checkpoint`` names (wherever its store now lies)."""
    return Artifact.at(cfg.eval.checkpoint, "finetune", "eval.checkpoint")


def config_slice(cfg: DictConfig) -> dict:
    # eval.remote is only an address: what is served there is hashed instead (below)
    ev = {k: v for k, v in plain(cfg.eval).items() if k != "remote"}
    out = {"eval": ev, "image_size": cfg.benchmark.image_size, "seed": cfg.seed,
           "task_indices": plain(cfg.benchmark.task_indices), "clutter": cfg.benchmark.clutter}
    if cfg.benchmark.kind != "tabletop":
        out["benchmark"] = plain(cfg.benchmark)
    if cfg.eval.policy == "checkpoint" and cfg.eval.checkpoint is not None:
        out["eval"] = {**out["eval"], "checkpoint": None}  # the artifact's key, not its path, identifies it
        out["checkpoint_key"] = checkpoint(cfg).key
    if cfg.eval.policy == "remote":
        out["served"] = _served(cfg)
    return out


def _served(cfg: DictConfig) -> dict:
    """What the server at ``eval.remote`` serves: the artifact and the decoding that decide its actions."""
    from cowvla.serving import PolicyClient

    if not cfg.eval.remote:
        raise UserError("eval.policy=remote: expected eval.remote=ws://HOST:PORT, the address `cowvla serve` prints")
    with PolicyClient(cfg.eval.remote) as client:
        return {k: client.metadata[k] for k in ("policy", "artifact_key", "temperature", "seed")}


@dataclass(frozen=True)
class EvalPolicy:
    """One ``eval.policy``: how to build it, and the upstream stages it reads."""

    make: Callable[[StageContext], Policy]
    needs: Callable[[DictConfig], list[str]] = lambda cfg: []


def _expert_chunks(ctx: StageContext) -> Policy:
    fast = FastTokenizer.load(ctx.input_path("fast") / TOKENIZER_DIR)
    lookahead = get_benchmark(ctx.cfg.benchmark).expert_lookahead()
    return ExpertChunkPolicy(fast, ctx.cfg.finetune.chunk_len, seed=ctx.cfg.seed, lookahead=lookahead)


def _replay(ctx: StageContext) -> Policy:
    demos = LeRobotDataset(ctx.input_path("data") / "demos")
    idle = get_benchmark(ctx.cfg.benchmark).idle_action()
    return ReplayPolicy([demos.episode(i) for i in range(demos.num_episodes)], idle)


def _checkpoint(ctx: StageContext) -> Policy:
    from cowvla.stages.finetune import load_policy

    ev = ctx.cfg.eval
    finetune = checkpoint(ctx.cfg) if ev.checkpoint is not None else ctx.inputs["finetune"]
    return load_policy(finetune, ctx.device, temperature=ev.temperature, seed=ctx.cfg.seed,
                       benchmark=get_benchmark(ctx.cfg.benchmark))


def _remote(ctx: StageContext) -> Policy:
    from cowvla.serving import PolicyClient

    benchmark = get_benchmark(ctx.cfg.benchmark)
    return PolicyClient(ctx.cfg.eval.remote, frames=benchmark.frames, views=benchmark.views)


POLICIES: dict[str, EvalPolicy] = {
    "checkpoint": EvalPolicy(_checkpoint, lambda cfg: ["finetune"] if cfg.eval.checkpoint is None else []),
    "scripted": EvalPolicy(lambda ctx: get_benchmark(ctx.cfg.benchmark).scripted_policy(ctx.cfg.seed)),
    "expert_chunks": EvalPolicy(_expert_chunks, lambda cfg: ["fast"]),
    "random": EvalPolicy(lambda ctx: RandomPolicy(seed=ctx.cfg.seed, action_dim=get_benchmark(ctx.cfg.benchmark).action_dim)),
    "replay": EvalPolicy(_replay, lambda cfg: ["data"]),
    "state_bc": EvalPolicy(lambda ctx: load_reference_policy(ctx, "state_bc"), lambda cfg: ["data", "state_bc"]),
    "pixel_bc": EvalPolicy(lambda ctx: load_reference_policy(ctx, "pixel_bc"), lambda cfg: ["data", "pixel_bc"]),
    "remote": EvalPolicy(_remote),
}


def make_policy(ctx: StageContext) -> Policy:
    return POLICIES[ctx.cfg.eval.policy].make(ctx)


def build(ctx: StageContext, out: Path) -> dict:
    ev = ctx.cfg.eval
    benchmark = get_benchmark(ctx.cfg.benchmark)
    policy = make_policy(ctx)
    task_indices = plain(ctx.cfg.benchmark.task_indices)
    initial_states = None
    if ev.initial_states == "demos":
        initial_states = LeRobotDataset(ctx.input_path("data") / "demos").seeds_by_task()
    elif ev.initial_states == "validation":
        initial_states = {t.global_index: benchmark.initial_states(t, ev.episodes_per_task, "validation")
                          for t in benchmark.tasks(list(ev.suites), task_indices)}
    try:
        result = evaluate(policy, list(ev.suites), ev.episodes_per_task, ctx.cfg.benchmark.image_size, ev.batch_size,
                          video_dir=out / "videos", n_videos=ev.n_videos, initial_states=initial_states,
                          task_indices=task_indices, benchmark=benchmark)
    finally:
        if hasattr(policy, "close"):  # a remote policy's connection
            policy.close()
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
    for suite, r in summary["suites"].items():  # every cell of the paper's tables with its interval
        metrics.update({f"ci_low/{suite}": r["ci_low"], f"ci_high/{suite}": r["ci_high"]})
    metrics.update({f"progress/{suite}": r["progress"]["mean"] for suite, r in summary["suites"].items()})
    average = summary["average"]
    metrics.update({"success/average": average["success"], "episodes": average["n"],
                    "ci_low/average": average["ci_low"], "ci_high/average": average["ci_high"],
                    "progress/average": average["progress"]["mean"]})
    if "grasp" in average:
        metrics["grasp/average"] = average["grasp"]["success"]
    if "final_distance" in average:
        metrics["final_distance/average"] = average["final_distance"]["mean"]
    if "decoding" in summary:
        metrics["decoding/repair_rate"] = summary["decoding"]["repair_rate"]
    return metrics
