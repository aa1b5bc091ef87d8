"""FSDP2 (``perf.shard=fsdp2``): each rank of a torchrun job holds 1/K of the decoder's weights.

DistributedDataParallel keeps a full copy of the weights, gradients and AdamW moments on every
rank: 16 bytes a parameter, 136 GB for the paper's 8.5B backbone, more than one GPU holds.
`shard` splits them with PyTorch's ``fully_shard``, one group per transformer layer (the classes
the Hugging Face backbone names in ``_no_split_modules``, as accelerate's FSDP policy does) and
the root for the rest (embeddings, LM head, motion query, latent head); a layer's weights are
gathered for its forward and backward only. Gradients are averaged over the ranks, as DDP does.

What leaves the job is never sharded: the saved decoder and the checkpoints hold full state
dicts, gathered onto rank 0's CPU (`full_state_dict`, `FullModel`, `FullOptimizer`). The decoder
is written as a one-process run writes it and loads without FSDP. A checkpoint holds the full
weights too, with the AdamW state keyed by parameter name (not by index), and resumes on any
number of ranks with ``perf.shard=fsdp2``.
"""

from __future__ import annotations

from collections import defaultdict

import torch
from torch.distributed.checkpoint.state_dict import (
    StateDictOptions,
    get_model_state_dict,
    get_optimizer_state_dict,
    set_model_state_dict,
    set_optimizer_state_dict,
)
from torch.distributed.fsdp import FSDPModule, fully_shard, register_fsdp_forward_method

GATHER = StateDictOptions(full_state_dict=True, cpu_offload=True)  # rank 0 gets it all, on CPU; others {}
# Every rank reads the full checkpoint and keeps its own shard (no broadcast needed).
SCATTER = StateDictOptions(full_state_dict=True)
# Parameters that never had a gradient (a loss term with weight 0) have no AdamW state to restore.
SCATTER_OPTIMIZER = StateDictOptions(full_state_dict=True, strict=False)


def shard(model: torch.nn.Module, method: str = "training_losses") -> None:
    """Shard ``model`` in place over the job's ranks: each transformer layer, then the root.

    ``method`` is the model's entry point (the training loop calls ``training_losses``, not
    ``forward``): FSDP gathers the root's weights around it.
    """
    layers = transformer_layers(model)
    if not layers:
        raise ValueError(f"perf.shard=fsdp2: {type(model).__name__} names no transformer layer class to shard")
    for layer in layers:
        fully_shard(layer)
    fully_shard(model)
    register_fsdp_forward_method(model, method)


def transformer_layers(model: torch.nn.Module) -> list[torch.nn.Module]:
    """The backbone's transformer layers: the classes a Hugging Face model names in ``_no_split_modules``
    (what FSDP2 shards one by one, and what ``perf.compile`` compiles)."""
    classes = {name for m in model.modules() for name in getattr(m, "_no_split_modules", None) or ()}
    return [m for m in model.modules() if type(m).__name__ in classes]


def is_sharded(model: torch.nn.Module) -> bool:
    return any(isinstance(m, FSDPModule) for m in model.modules())


def full_state_dict(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """The full weights of a sharded ``model`` (a collective: every rank calls it; rank 0's CPU
    gets them, the others ``{}``); tied weights once, under the name ``safetensors.save_model``
    keeps (the first in sorted order), so the file is the one an unsharded model writes."""
    state = get_model_state_dict(model, options=GATHER)
    names = defaultdict(list)
    for name, param in model.named_parameters(remove_duplicate=False):
        names[id(param)].append(name)
    tied = {name for group in names.values() for name in sorted(group)[1:]}
    return {k: v.contiguous() for k, v in state.items() if k not in tied}


class FullModel:
    """A sharded model as a checkpoint sees it: ``state_dict`` gathers, ``load_state_dict`` scatters."""

    def __init__(self, model: torch.nn.Module):
        self.model = model

    def state_dict(self) -> dict:
        return get_model_state_dict(self.model, options=GATHER)

    def load_state_dict(self, state: dict) -> None:
        set_model_state_dict(self.model, state, options=SCATTER)


class FullOptimizer:
    """A sharded model's optimizer as a checkpoint sees it (its state keyed by parameter name)."""

    def __init__(self, model: torch.nn.Module, optimizer: torch.optim.Optimizer):
        self.model, self.optimizer = model, optimizer

    def state_dict(self) -> dict:
        return get_optimizer_state_dict(self.model, self.optimizer, options=GATHER)

    def load_state_dict(self, state: dict) -> None:
        set_optimizer_state_dict(self.model, self.optimizer, state, options=SCATTER_OPTIMIZER)
