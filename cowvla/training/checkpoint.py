"""Atomic, resumable training checkpoints (model, optimizers, scheduler, RNG, step, training
seconds so far), without pickle.

One safetensors file: every tensor (weights, optimizer moments, RNG states) as a named tensor,
and everything else (step, learning rates, betas, Python's RNG state) as JSON in the file's
header metadata, with each tensor replaced by a reference to its name. Loading parses JSON and
raw tensor bytes only, so a checkpoint someone hands you cannot run code; a pickle (an older
``torch.save`` checkpoint, or a crafted one) is refused with one line.

Written to a temporary file and renamed, so a process killed mid-write leaves the previous
checkpoint intact. The data position is the step (see :mod:`cowvla.training.batches`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file

from cowvla.errors import StorageError, UserError
from cowvla.training.seed import rng_state, set_rng_state

CHECKPOINT_NAME = "last.safetensors"
STATE_KEY = "cowvla_checkpoint"  # the header metadata entry holding the JSON state


def _encode(value: Any, tensors: dict[str, torch.Tensor], where: str) -> Any:
    """``value`` as JSON, its tensors and arrays moved into ``tensors`` (named ``<n>:<path>``, unique by n)."""
    if isinstance(value, torch.Tensor):
        name = f"{len(tensors)}:{where}"
        tensors[name] = value.detach().cpu().contiguous().clone()  # clone: tied weights share storage
        return {"__tensor__": name}
    if isinstance(value, np.ndarray):
        name = f"{len(tensors)}:{where}"
        tensors[name] = torch.from_numpy(value.copy())
        return {"__ndarray__": name}
    if isinstance(value, dict):  # keys kept with their type: optimizer state is keyed by int
        return {"__dict__": [[k, _encode(v, tensors, f"{where}.{k}")] for k, v in value.items()]}
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v, tensors, f"{where}.{i}") for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [_encode(v, tensors, f"{where}.{i}") for i, v in enumerate(value)]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"checkpoint: cannot store {where} of type {type(value).__name__} without pickle")


def _decode(value: Any, tensors: dict[str, torch.Tensor]) -> Any:
    if isinstance(value, list):
        return [_decode(v, tensors) for v in value]
    if not isinstance(value, dict):
        return value
    if "__tensor__" in value:
        return tensors[value["__tensor__"]]
    if "__ndarray__" in value:
        return tensors[value["__ndarray__"]].numpy()
    if "__tuple__" in value:
        return tuple(_decode(v, tensors) for v in value["__tuple__"])
    return {k: _decode(v, tensors) for k, v in value["__dict__"]}


def training_state(step: int, modules: dict, optimizers: dict, schedulers: dict, seconds: float = 0.0) -> dict:
    """What a checkpoint holds; ``seconds``: wall time spent training up to ``step``, over every
    process that trained it. Every rank calls it when the model is sharded: gathering is collective."""
    return {
        "step": step,
        "seconds": seconds,
        "modules": {k: m.state_dict() for k, m in modules.items()},
        "optimizers": {k: o.state_dict() for k, o in optimizers.items()},
        "schedulers": {k: s.state_dict() for k, s in schedulers.items()},
        "rng": rng_state(),
    }


def save_checkpoint(path: Path, step: int, modules: dict, optimizers: dict, schedulers: dict) -> None:
    write_checkpoint(path, training_state(step, modules, optimizers, schedulers))


def write_checkpoint(path: Path, state: dict) -> None:
    """Write a `training_state` atomically."""
    step = state["step"]
    tensors: dict[str, torch.Tensor] = {}
    header = json.dumps(_encode(state, tensors, "state"))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        save_file(tensors, tmp, metadata={STATE_KEY: header, "step": str(step), "seconds": repr(float(state["seconds"]))})
    except (SafetensorError, OSError) as exc:  # disk full, quota, file-size limit
        tmp.unlink(missing_ok=True)
        raise StorageError(f"{path}: writing the step-{step} checkpoint failed ({str(exc).splitlines()[0]}); "
                           "the previous checkpoint is intact; make room and rerun to resume") from None
    os.replace(tmp, path)


def _metadata(path: Path) -> dict[str, str]:
    """A checkpoint's header metadata (parsed without reading the tensors); a UserError when it is not one."""
    try:
        with safe_open(str(path), framework="pt") as f:
            metadata = f.metadata() or {}
    except (SafetensorError, OSError) as exc:
        raise UserError(f"{path}: not a cowvla checkpoint ({str(exc).splitlines()[0]}); expected safetensors "
                        "(pickled checkpoints are refused: loading one can run code); "
                        "delete it to restart the stage from step 0") from None
    if STATE_KEY not in metadata:
        raise UserError(f"{path}: a safetensors file without the {STATE_KEY!r} header; expected a cowvla "
                        "checkpoint; delete it to restart the stage from step 0")
    return metadata


def checkpoint_step(path: Path) -> int:
    """The step a checkpoint was taken at, read from its header alone."""
    return int(_metadata(path)["step"])


def checkpoint_seconds(path: Path) -> float:
    """The training seconds a checkpoint's step took, read from its header alone (0 for a
    checkpoint written before the header carried them)."""
    return float(_metadata(path).get("seconds", 0.0))


def load_checkpoint(path: Path, modules: dict, optimizers: dict, schedulers: dict) -> int:
    """Restore everything saved by :func:`save_checkpoint`; returns the step to continue from."""
    encoded = json.loads(_metadata(path)[STATE_KEY])
    state = _decode(encoded, load_file(path))
    for k, m in modules.items():
        m.load_state_dict(state["modules"][k])
    for k, o in optimizers.items():
        o.load_state_dict(state["optimizers"][k])
    for k, s in schedulers.items():
        s.load_state_dict(state["schedulers"][k])
    set_rng_state(state["rng"])
    return int(state["step"])
