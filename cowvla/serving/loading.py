"""Loading a servable artifact once for ``cowvla serve``: its weights, and what its clients must send.

Servable artifacts (`SERVABLE`, by the artifact's stage): ``finetune`` (the co-fine-tuned
decoder, greedy unless a temperature is given) and the learnability ladder's reference policies
``pixel_bc`` (the main view) and ``state_bc`` (the simulator's privileged state, which the
client sends with each observation).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import partial
from pathlib import Path

import torch
from omegaconf import OmegaConf

from cowvla.artifacts import MANIFEST, Artifact
from cowvla.benchmarks import get_benchmark
from cowvla.errors import UserError
from cowvla.serving.served import ServedPolicy, served_views


def _data_benchmark(artifact: Artifact):
    """The benchmark the artifact's data came from, and its image size."""
    config = artifact.input("data").manifest["config"]["benchmark"]
    return get_benchmark(OmegaConf.create(config)), int(config["image_size"])


def _finetune(artifact: Artifact, device, temperature: float, seed: int) -> ServedPolicy:
    from cowvla.stages.finetune import policy_maker, trained_views

    new_policy = partial(policy_maker(artifact, device), temperature=temperature, seed=seed, frames=served_views)
    probe = new_policy()
    _, image_size = _data_benchmark(artifact)
    return ServedPolicy(new_policy, "finetune", artifact.key, tuple(trained_views(artifact)), image_size, None,
                        probe.fast.action_dim, probe.chunk_len, temperature, seed)


def _reference(artifact: Artifact, device, temperature: float, seed: int) -> ServedPolicy:
    from cowvla.stages.reference_bc import reference_policy_maker
    from cowvla.stages.vla_common import text_ids

    new_policy = reference_policy_maker(artifact, text_ids(artifact.input("data").path), device)
    config = new_policy().model.config
    if artifact.stage == "state_bc":
        views, image_size, state_dim = (), None, config.state_dim
    else:  # pixel_bc sees the main view
        benchmark, _ = _data_benchmark(artifact)
        views, image_size, state_dim = benchmark.views[:1], config.image_size, None
    return ServedPolicy(new_policy, artifact.stage, artifact.key, tuple(views), image_size, state_dim,
                        config.action_dim, config.chunk_len, temperature, seed)


SERVABLE: dict[str, Callable[..., ServedPolicy]] = {"finetune": _finetune, "pixel_bc": _reference, "state_bc": _reference}


def load_served_policy(path: str | Path, device: torch.device | str = "cpu", temperature: float = 0.0,
                       seed: int = 0) -> ServedPolicy:
    """The policy of the artifact folder ``path`` (a finetune, pixel_bc or state_bc artifact)."""
    manifest = Path(path) / MANIFEST
    try:
        stage = json.loads(manifest.read_text()).get("stage")
    except (OSError, ValueError, AttributeError):
        stage = "finetune"  # Artifact.at names what is wrong with the folder
    if stage not in SERVABLE:
        raise UserError(f"checkpoint={path}: a {stage!r} artifact; expected one of {', '.join(SERVABLE)}")
    return SERVABLE[stage](Artifact.at(path, stage, "checkpoint"), device, temperature, seed)
