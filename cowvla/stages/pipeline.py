"""Run the stage graph for one config: build what is missing, reuse what is cached.

``run_pipeline(cfg, target="eval")`` walks the stages the variant needs in dependency order,
computes each key from its config slice, its inputs' keys and its stage version, and either
reuses the artifact or builds it inside a tracked run (one W&B run per executed stage). It
prints one line per stage saying whether it was reused or ran, and how long it took. With
``perf.concurrent_stages`` on a CPU, nodes that do not depend on each other are built side by
side instead (`cowvla.stages.scheduler`), with the same keys.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import SCRATCH_DIR, Artifact, ArtifactStore
from cowvla.errors import UserError
from cowvla.stages.base import Stage, StageContext
from cowvla.stages.graph import StageOutcome, by_stage, plan_keys, runs_root, store_for
from cowvla.stages.registry import STAGES
from cowvla.tracking import start_run
from cowvla.training import distributed
from cowvla.training.distributed import SINGLE, World
from cowvla.training.loop import pick_device
from cowvla.training.seed import seed_everything


def build_inputs(cfg: DictConfig, node: str, log=print) -> dict[str, Artifact]:
    """The artifacts ``node`` reads, by stage name, built or reused as `run_pipeline` would,
    without building ``node`` itself (what `cowvla bench train` times a stage's setup on)."""
    done: dict[str, StageOutcome] = {}
    for dep in STAGES[node].inputs(cfg):
        done.update(run_pipeline(cfg, target=dep, log=log))
    return by_stage(STAGES[node].inputs(cfg), {name: outcome.artifact for name, outcome in done.items()})


def concurrent(cfg: DictConfig) -> bool:
    """Whether independent stages run side by side (`cowvla.stages.scheduler`): asked for, on the
    CPU, in one process (torchrun's ranks build stages together), with at least 2 cores to share."""
    from cowvla.stages.scheduler import core_budget

    return (cfg.perf.concurrent_stages and int(os.environ.get("WORLD_SIZE", "1")) == 1
            and pick_device(cfg.device).type == "cpu" and core_budget(cfg) >= 2)


def run_pipelines(jobs: list[tuple[DictConfig, str]], log=print) -> list[dict[str, StageOutcome]]:
    """Several ``(cfg, target)`` pipelines (a main job and its baselines): side by side where
    `concurrent` allows (a stage they share is built once), else one after the other."""
    if len(jobs) > 0 and concurrent(jobs[0][0]):
        from cowvla.stages.scheduler import run_concurrently

        return run_concurrently(jobs, log=log)
    return [_run_serially(cfg, target, log) for cfg, target in jobs]


def run_pipeline(cfg: DictConfig, target: str = "eval", log=print) -> dict[str, StageOutcome]:
    """Build ``target`` and what it needs for ``cfg``; node -> outcome."""
    return run_pipelines([(cfg, target)], log=log)[0]


def _run_serially(cfg: DictConfig, target: str, log) -> dict[str, StageOutcome]:
    if cfg.threads > 0:
        # On a shared machine one thread per process avoids OpenMP threads waiting on each other.
        torch.set_num_threads(cfg.threads)
    world = distributed.init(cfg.device)
    store, device = store_for(cfg), distributed.device_for(pick_device(cfg.device), world)
    keys = plan_keys(cfg, target)
    if world.distributed and cfg.perf.shard == "fsdp2" and "finetune" in keys and cfg.finetune.curve_every > 0:
        raise UserError("perf.shard=fsdp2 with finetune.curve_every>0: the learning curve runs on rank 0 alone, "
                        "which a sharded decoder cannot; set finetune.curve_every=0 (preset=paper does)")
    outcomes: dict[str, StageOutcome] = {}
    reseed = True
    for name, key in keys.items():
        stage = STAGES[name]
        inputs = by_stage(stage.inputs(cfg), {dep: o.artifact for dep, o in outcomes.items()})
        config_slice = stage.config_slice(cfg)
        collective = world.distributed and stage.distributed
        started = time.perf_counter()
        ran = False

        def builder(work_dir: Path, stage=stage, inputs=inputs, key=key, reseed=reseed, collective=collective) -> dict:
            nonlocal ran
            ran = True
            if collective:
                distributed.broadcast(True, world)  # the other ranks start training this stage with us
            # Model initialisation must not depend on which stages ran earlier in this process,
            # except for a cache built for this very stage just before it (Stage.feeds_next).
            if reseed:
                seed_everything(cfg.seed)
            with start_run(cfg, stage.name, key, runs_root(cfg), {d: a.key for d, a in inputs.items()}) as run:
                ctx = StageContext(cfg=cfg, store=store, inputs=inputs, device=device, tracker=run,
                                   world=world if collective else SINGLE)
                metrics = stage.build(ctx, work_dir)
                run.summarize(metrics)
            return metrics

        if world.main:
            artifact, _ = store.build(stage.name, key, config_slice, {d: a.key for d, a in inputs.items()}, builder,
                                      force=stage.name in cfg.stages.force or name in cfg.stages.force,
                                      verify=cfg.artifacts.verify, on_damage=cfg.artifacts.on_damage,
                                      warn=lambda line: print(line, file=sys.stderr), version=stage.version)
            if collective and not ran:
                distributed.broadcast(False, world)  # reused: nobody trains
        elif collective and distributed.broadcast(None, world):
            ran = True
            _train_alongside(cfg, stage, store, key, inputs, device, world)
        distributed.barrier(world)  # rank 0 has put the artifact in place
        if not world.main:
            artifact = store.get(stage.name, key)
        seconds = time.perf_counter() - started
        outcomes[name] = StageOutcome(name, key, not ran, seconds, artifact)
        reseed = not (ran and stage.feeds_next)
        if world.main:
            log(f"[{'ran   ' if ran else 'reused'}] {name:<16} {key}  {seconds:7.1f}s  {artifact.path}")
            sys.stdout.flush()
    return outcomes


def _train_alongside(cfg: DictConfig, stage: Stage, store: ArtifactStore, key: str, inputs: dict[str, Artifact],
                     device: torch.device, world: World) -> None:
    """A rank other than 0 trains ``stage`` with rank 0: what it writes goes to a scratch folder
    (dropped), except that the folder's ``checkpoints`` is rank 0's, so resuming reads the same state."""
    local = OmegaConf.merge(cfg, {"tracker": {"kind": "none", "mode": "disabled"}})
    with tempfile.TemporaryDirectory(prefix=f"cowvla-rank{world.rank}-") as scratch:
        work = Path(scratch)
        (work / SCRATCH_DIR).symlink_to(store.work_path(stage.name, key) / SCRATCH_DIR, target_is_directory=True)
        seed_everything(cfg.seed)
        with start_run(local, stage.name, key, work / "runs") as run:
            stage.build(StageContext(cfg=cfg, store=store, inputs=inputs, device=device, tracker=run, world=world), work)
