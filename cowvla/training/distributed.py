"""Ranks under ``torchrun``: the process group, each rank's device, and who writes.

``torchrun --nproc_per_node=K -m cowvla train …`` starts K processes with ``RANK``,
``LOCAL_RANK`` and ``WORLD_SIZE`` set. `init` joins them in one process group (gloo on CPU,
nccl on GPU); every rank then runs the same pipeline (`cowvla.stages.pipeline`): rank 0 builds
each upstream artifact while the others wait, and the VLA stages are trained by all ranks with
DistributedDataParallel. Without torchrun everything here is the one-process case (rank 0 of 1).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from datetime import timedelta

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class World:
    """This process's place among the ranks of one job."""

    rank: int = 0
    size: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        """Whether this rank writes: artifacts, checkpoints, W&B runs, printed tables."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.size > 1


SINGLE = World()
# Ranks other than 0 wait at a barrier while rank 0 builds an upstream artifact alone, which at
# the paper's scale takes hours (the extractor); the default 30 minutes would end the job.
WAIT_FOR_RANK0 = timedelta(hours=48)
_left = False  # set by `shutdown`: a rank that left its job does not join again


def init(device: str) -> World:
    """Join the torchrun job (once per process); `SINGLE` when not started by torchrun."""
    size = int(os.environ.get("WORLD_SIZE", "1"))
    if size == 1 or _left:
        return SINGLE
    cuda = device == "cuda" or (device == "auto" and torch.cuda.is_available())
    if not dist.is_initialized():
        dist.init_process_group("nccl" if cuda else "gloo", timeout=WAIT_FOR_RANK0)
    local = int(os.environ.get("LOCAL_RANK", "0"))
    if cuda:
        torch.cuda.set_device(local)
    return World(dist.get_rank(), size, local)


def current() -> World:
    """The job this process is in now (`SINGLE` before `init` or after `shutdown`)."""
    if not dist.is_initialized():
        return SINGLE
    return World(dist.get_rank(), dist.get_world_size(), int(os.environ.get("LOCAL_RANK", "0")))


def device_for(device: torch.device, world: World) -> torch.device:
    """The device this rank trains on: each rank its own ``cuda:LOCAL_RANK``."""
    return torch.device("cuda", world.local_rank) if device.type == "cuda" else device


def barrier(world: World) -> None:
    if world.distributed:
        dist.barrier()


def broadcast(value, world: World):
    """Rank 0's ``value`` on every rank (a small picklable object)."""
    if not world.distributed:
        return value
    box = [value]
    dist.broadcast_object_list(box, src=0)
    return box[0]


def mean(value: float, world: World) -> float:
    """The mean of a per-rank scalar over the ranks (the loss of the global batch to log)."""
    if not world.distributed:
        return value
    t = torch.tensor([value], dtype=torch.float64)
    if dist.get_backend() == "nccl":
        t = t.cuda()
    dist.all_reduce(t)
    return float(t.item()) / world.size


def shutdown() -> None:
    """Leave the job: what runs after this (rank 0's baselines and tables) is one process again."""
    global _left
    _left = True
    if dist.is_initialized():
        dist.destroy_process_group()
