"""Stage ``eval``: closed-loop success on the fixed initial states of every suite.

Policies (``eval.policy``): ``checkpoint`` — the variant's co-fine-tuned decoder (or a
finetune artifact given as ``eval.checkpoint``); ``scripted`` — the expert; ``random``;
``replay`` — a recorded demo of the same task from another initial state, open loop;
``expert_chunks`` — the noise-free expert's chunks of ``finetune.chunk_len`` steps sent
through the run's FAST tokenizer and executed open loop (the action interface's ceiling);
``state_bc`` / ``pixel_bc`` — the reference policies of the learnability ladder (their stages
train them first when their artifacts are missing).
Writes ``summary.json`` (per task, per suite, average; counts and Wilson 95% intervals),
``episodes.csv``, ``table.txt`` and a few rollout videos, and logs them to W&B.
``eval.initial_states=demos`` starts every episode from a demo's own initial state instead
(seen in training), so the gap to the held-out states separates fitting from generalising;
``eval.initial_states=validation`` uses the validation seeds, disjoint from both, on which any
choice made by looking at success is made.
"""

from __future__ import annotations

import json
from pathlib import Path

from omegaconf import DictConfig

from cowvla.artifacts import MANIFEST
from cowvla.data.lerobot import LeRobotDataset
from cowvla.errors import UserError
from cowvla.envs.tabletop import validation_seeds
from cowvla.evaluation import ExpertChunkPolicy, RandomPolicy, ReplayPolicy, ScriptedPolicy, evaluate
from cowvla.evaluation.evaluator import suite_tasks
from cowvla.stages.base import StageContext, plain
from cowvla.stages.fast import TOKENIZER_DIR
from cowvla.stages.reference_bc import load_reference_policy
from cowvla.tokenizers.fast import FastTokenizer


REFERENCE_POLICIES = ("state_bc", "pixel_bc")


def inputs(cfg: DictConfig) -> list[str]:
    policy = cfg.eval.policy
    if policy == "checkpoint" and cfg.eval.checkpoint is None:
        return ["finetune"]
    needs = []
    if policy == "replay" or cfg.eval.initial_states == "demos":
        needs.append("data")
    if policy == "expert_chunks":
        needs.append("fast")
    if policy in REFERENCE_POLICIES:
        needs += ["data", policy]
    return list(dict.fromkeys(needs))


def checkpoint_key(path: str) -> str:
    manifest = Path(path) / MANIFEST
    if not manifest.is_file():
        raise UserError(f"eval.checkpoint={path}: not a finetune artifact (no {MANIFEST}); "
                        "expected a directory like artifacts/finetune/<key>")
    meta = json.loads(manifest.read_text())
    if meta.get("stage") != "finetune":
        raise UserError(f"eval.checkpoint={path}: a {meta.get('stage')!r} artifact; expected a finetune artifact")
    return meta["key"]


def config_slice(cfg: DictConfig) -> dict:
    out = {"eval": plain(cfg.eval), "image_size": cfg.benchmark.image_size, "seed": cfg.seed,
           "task_indices": plain(cfg.benchmark.task_indices), "clutter": cfg.benchmark.clutter}
    if cfg.eval.policy == "checkpoint" and cfg.eval.checkpoint is not None:
        out["eval"] = {**out["eval"], "checkpoint": None}  # the artifact's key, not its path, identifies it
        out["checkpoint_key"] = checkpoint_key(cfg.eval.checkpoint)
    return out


def make_policy(ctx: StageContext):
    ev = ctx.cfg.eval
    if ev.policy == "scripted":
        return ScriptedPolicy(seed=ctx.cfg.seed)
    if ev.policy == "expert_chunks":
        fast = FastTokenizer.load(ctx.input_path("fast") / TOKENIZER_DIR)
        return ExpertChunkPolicy(fast, ctx.cfg.finetune.chunk_len, seed=ctx.cfg.seed)
    if ev.policy in REFERENCE_POLICIES:
        return load_reference_policy(ev.policy, ctx.input_path(ev.policy), ctx.input_path("data"), ctx.device)
    if ev.policy == "random":
        return RandomPolicy(seed=ctx.cfg.seed)
    if ev.policy == "replay":
        demos = LeRobotDataset(ctx.input_path("data") / "demos")
        return ReplayPolicy([demos.episode(i) for i in range(demos.num_episodes)])
    from cowvla.policy.vla_policy import VLAPolicy

    directory = Path(ev.checkpoint) if ev.checkpoint is not None else ctx.input_path("finetune")
    return VLAPolicy.from_artifact(directory, ctx.device, temperature=ev.temperature, seed=ctx.cfg.seed)


def build(ctx: StageContext, out: Path) -> dict:
    ev = ctx.cfg.eval
    policy = make_policy(ctx)
    task_indices = plain(ctx.cfg.benchmark.task_indices)
    initial_states = None
    if ev.initial_states == "demos":
        initial_states = LeRobotDataset(ctx.input_path("data") / "demos").seeds_by_task()
    elif ev.initial_states == "validation":
        initial_states = {t.global_index: validation_seeds(t.suite, t.index, ev.episodes_per_task)
                          for t in suite_tasks(list(ev.suites), task_indices)}
    result = evaluate(policy, list(ev.suites), ev.episodes_per_task, ctx.cfg.benchmark.image_size, ev.batch_size,
                      video_dir=out / "videos", n_videos=ev.n_videos, initial_states=initial_states,
                      task_indices=task_indices, clutter=ctx.cfg.benchmark.clutter)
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
