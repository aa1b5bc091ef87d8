"""What a pipeline stage is: a config slice, its inputs, and a builder that fills a directory.

A stage's artifact key is the hash of ``config_slice(cfg)``, its inputs' keys and its
``version``, so changing a fine-tuning value leaves data, tokenizers, extractor and pre-training
untouched, and a change to what a stage's code computes (its version bumped) rebuilds it and
everything downstream.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import Artifact, ArtifactStore
from cowvla.training.distributed import SINGLE, World

# A stage that trains a model saves it with ``save_pretrained`` into this folder of its artifact;
# the key of such a stage hashes MODEL_FILES too, so artifacts saved another way are not reused.
MODEL_DIR = "model"
MODEL_FILES = "model/{config.json,model.safetensors}"


@dataclass
class StageContext:
    """Everything a builder may use: the config, its upstream artifacts, the store, a device,
    and the ranks that build it together (`SINGLE` unless the stage is ``distributed``)."""

    cfg: DictConfig
    store: ArtifactStore
    inputs: dict[str, Artifact]
    device: torch.device
    tracker: Any = None
    world: World = SINGLE

    def input_path(self, stage: str) -> Path:
        if stage not in self.inputs:
            raise KeyError(f"stage input {stage!r} is not available; inputs: {sorted(self.inputs)}")
        return self.inputs[stage].path


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline.

    Parameters:
        name: stage name (artifact folder name, W&B job_type).
        inputs: upstream stage names this stage reads, given the config.
        config_slice: the part of the config that changes the output (hashed into the key).
        build: fills the work directory and returns the artifact's metrics.
        version: the version of what ``build`` computes: the ``VERSION`` of the stage's module,
            bumped by whoever changes its output (tests/stages/test_stage_versions.py catches
            an output that changed under an unchanged version).
        enabled: whether the configured variant uses this stage at all.
        feeds_next: when built, the next node goes on with this node's random stream instead
            of starting from the seed (a cache built for its consumer, as if inside its run).
        distributed: under torchrun, trained by every rank with DDP (else rank 0 builds it alone).
    """

    name: str
    inputs: Callable[[DictConfig], list[str]]
    config_slice: Callable[[DictConfig], dict]
    build: Callable[[StageContext, Path], dict]
    version: int
    enabled: Callable[[DictConfig], bool] = lambda cfg: True
    feeds_next: bool = False
    distributed: bool = False


def plain(node: Any) -> Any:
    """A config node as plain Python containers (for hashing and manifests)."""
    return OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
