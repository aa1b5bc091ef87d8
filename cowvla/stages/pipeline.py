"""Run the stage graph for one config: build what is missing, reuse what is cached.

``run_pipeline(cfg, target="eval")`` walks the stages the variant needs in dependency order,
computes each key from its config slice and its inputs' keys, and either reuses the artifact
or builds it inside a tracked run (one W&B run per executed stage). It prints one line per
stage saying whether it was reused or ran, and how long it took.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig

from cowvla.artifacts import Artifact, ArtifactStore, artifact_key
from cowvla.errors import UserError
from cowvla.stages.base import StageContext
from cowvla.stages.registry import STAGE_NAMES, STAGE_ORDER, STAGES, check_choices
from cowvla.tracking import start_run
from cowvla.training.loop import pick_device
from cowvla.training.seed import seed_everything


@dataclass
class StageOutcome:
    stage: str
    key: str
    reused: bool
    seconds: float
    artifact: Artifact


def store_for(cfg: DictConfig) -> ArtifactStore:
    return ArtifactStore(Path(cfg.paths.root) / cfg.paths.artifacts)


def runs_root(cfg: DictConfig) -> Path:
    return Path(cfg.paths.root) / cfg.paths.runs


def required_stages(cfg: DictConfig, target: str) -> list[str]:
    """The enabled nodes ``target`` depends on (itself included), in pipeline order."""
    needed: set[str] = set()

    def visit(name: str) -> None:
        if name in needed:
            return
        stage = STAGES[name]
        if not stage.enabled(cfg):
            return
        needed.add(name)
        for dep in stage.inputs(cfg):
            visit(dep)

    visit(target)
    return [name for name in STAGE_ORDER if name in needed]


def _by_stage(stage_inputs: list[str], done: dict) -> dict:
    """A node's inputs, named by their stage (``latents/pretrain`` is pretrain's ``latents``)."""
    return {STAGES[dep].name: done[dep] for dep in stage_inputs if dep in done}


def plan_keys(cfg: DictConfig, target: str = "eval") -> dict[str, str]:
    """Node → artifact key for this config, without building anything."""
    check_choices(cfg)
    keys: dict[str, str] = {}
    for name in required_stages(cfg, target):
        stage = STAGES[name]
        keys[name] = artifact_key(stage.name, stage.config_slice(cfg), _by_stage(stage.inputs(cfg), keys))
    return keys


def run_pipeline(cfg: DictConfig, target: str = "eval", log=print) -> dict[str, StageOutcome]:
    unknown = [s for s in cfg.stages.force if s not in STAGE_NAMES and s not in STAGES]
    if unknown:
        raise UserError(f"stages.force: unknown stage(s) {unknown}; expected some of {list(STAGE_NAMES)}")
    if cfg.threads > 0:
        # On a shared machine one thread per process avoids OpenMP threads waiting on each other.
        torch.set_num_threads(cfg.threads)
    store, device = store_for(cfg), pick_device(cfg.device)
    keys = plan_keys(cfg, target)
    outcomes: dict[str, StageOutcome] = {}
    reseed = True
    for name, key in keys.items():
        stage = STAGES[name]
        inputs = _by_stage(stage.inputs(cfg), {dep: o.artifact for dep, o in outcomes.items()})
        config_slice = stage.config_slice(cfg)
        started = time.perf_counter()
        ran = False

        def builder(work_dir: Path, stage=stage, inputs=inputs, key=key, reseed=reseed) -> dict:
            nonlocal ran
            ran = True
            # Model initialisation must not depend on which stages ran earlier in this process,
            # except for a cache built for this very stage just before it (Stage.feeds_next).
            if reseed:
                seed_everything(cfg.seed)
            with start_run(cfg, stage.name, key, runs_root(cfg), {d: a.key for d, a in inputs.items()}) as run:
                ctx = StageContext(cfg=cfg, store=store, inputs=inputs, device=device, tracker=run)
                metrics = stage.build(ctx, work_dir)
                run.summarize(metrics)
            return metrics

        artifact, _ = store.build(stage.name, key, config_slice, {d: a.key for d, a in inputs.items()}, builder,
                                  force=stage.name in cfg.stages.force or name in cfg.stages.force,
                                  verify=cfg.artifacts.verify, on_damage=cfg.artifacts.on_damage,
                                  warn=lambda line: print(line, file=sys.stderr))
        seconds = time.perf_counter() - started
        outcomes[name] = StageOutcome(name, key, not ran, seconds, artifact)
        reseed = not (ran and stage.feeds_next)
        log(f"[{'ran   ' if ran else 'reused'}] {name:<16} {key}  {seconds:7.1f}s  {artifact.path}")
        sys.stdout.flush()
    return outcomes
