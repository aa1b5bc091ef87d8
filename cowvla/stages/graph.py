"""The stage graph of one config, without building anything: which nodes a target needs, in
order, and each node's artifact key; what building a node leaves (`StageOutcome`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from cowvla.artifacts import Artifact, ArtifactStore, artifact_key
from cowvla.stages.registry import STAGE_ORDER, STAGES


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


def by_stage(stage_inputs: list[str], done: dict) -> dict:
    """A node's inputs, named by their stage (``latents/pretrain`` is pretrain's ``latents``)."""
    return {STAGES[dep].name: done[dep] for dep in stage_inputs if dep in done}


def plan_keys(cfg: DictConfig, target: str = "eval") -> dict[str, str]:
    """Node → artifact key for this config, without building anything."""
    keys: dict[str, str] = {}
    for name in required_stages(cfg, target):
        stage = STAGES[name]
        keys[name] = artifact_key(stage.name, stage.config_slice(cfg), by_stage(stage.inputs(cfg), keys),
                                  stage.version)
    return keys
