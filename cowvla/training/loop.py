"""The training loop every trained stage shares.

A stage hands over a model whose ``training_losses(batch, step)`` returns ``(loss, metrics)``,
a ``make_batch(draw)`` function (``draw``: a `cowvla.training.batches.Draw`, the step's dataset
indices and the pass over the dataset each belongs to), its optimisation config and the run's speed
switches (``perf``, the config's ``perf.*``: how fast, never what). The loop owns AdamW with
linear warm-up and cosine decay, gradient clipping, bf16 autocast on GPU (fp32 on CPU unless
``perf.cpu_bf16``), DistributedDataParallel when the stage is trained by every rank of a torchrun
job (``world``; see `cowvla.training.distributed`) or FSDP2 with ``perf.shard="fsdp2"``
(`cowvla.training.sharding`), a progress bar with loss and throughput, periodic metrics, atomic
checkpoints (rank 0 writes, every rank resumes from them), and the NaN/Inf guard. An
optional adversary (the extractor's PatchGAN discriminator) is stepped after the generator with
its own optimizer. ``perf.prefetch`` collates the next batch on a background thread while this
one trains.

    result = train(model, make_batch, dataset_size, optim_cfg, work_dir, tracker, seed, cfg.perf)
"""

from __future__ import annotations

import math
import queue
import resource
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from tqdm import tqdm

from cowvla.errors import NonFiniteLossError
from cowvla.training import sharding
from cowvla.training.batches import BatchOrder, Draw
from cowvla.training.checkpoint import (CHECKPOINT_NAME, checkpoint_seconds, load_checkpoint, training_state,
                                        write_checkpoint)
from cowvla.training.distributed import SINGLE, World, mean
from cowvla.training.seed import seed_everything

Batch = dict[str, Any]


@dataclass
class Adversary:
    """A second player trained after each generator step (GAN discriminator)."""

    module: torch.nn.Module
    losses: Callable[[Batch, int], tuple[torch.Tensor, dict[str, float]] | None]  # None: inactive
    lr: float


@dataclass
class TrainResult:
    steps: int
    resumed_from: int
    final_metrics: dict[str, float]
    samples_per_s: float
    tokens_per_s: float
    peak_memory_gb: float
    seconds: float  # wall time of this call; samples_per_s and tokens_per_s are over it
    total_seconds: float  # wall time of every step to optim.steps, the runs resumed from included
    step_seconds: list[float]  # wall time of each step run here, batch making included


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise RuntimeError("device=cuda requested but no CUDA device is available")
    return torch.device(name)


def warmup_cosine(optimizer: torch.optim.Optimizer, warmup: int, total: int) -> torch.optim.lr_scheduler.LambdaLR:
    def factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / max(1, warmup)
        progress = (step - warmup) / max(1, total - warmup)
        return 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))

    return torch.optim.lr_scheduler.LambdaLR(optimizer, factor)


def peak_memory_gb(device: torch.device) -> float:
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2**30
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # Linux reports KiB


def _to_device(batch: Batch, device: torch.device) -> Batch:
    return {k: v.to(device, non_blocking=True) if torch.is_tensor(v) else v for k, v in batch.items()}


def training_autocast(device: torch.device, cpu_bf16: bool = False) -> torch.autocast:
    """bf16 autocast on CUDA, and on CPU when ``cpu_bf16`` (``perf.cpu_bf16``); otherwise fp32."""
    if device.type == "cuda":
        return torch.autocast("cuda", dtype=torch.bfloat16)
    return torch.autocast("cpu", dtype=torch.bfloat16, enabled=cpu_bf16)


def train(
    model: torch.nn.Module,
    make_batch: Callable[[Draw], Batch],
    dataset_size: int,
    optim: Any,
    work_dir: Path,
    tracker: Any,
    seed: int,
    perf: Any,
    device: torch.device = torch.device("cpu"),
    adversary: Adversary | None = None,
    desc: str = "train",
    on_checkpoint: Callable[[int], None] | None = None,
    world: World = SINGLE,
) -> TrainResult:
    """Train ``model`` for ``optim.steps`` steps, resuming from ``work_dir/checkpoints``.

    With ``world.distributed`` every rank calls this with the same arguments; each draws its
    share of the global batch ``optim.batch_size`` and gradients are all-reduced. Only rank 0
    writes checkpoints and logs; every rank resumes from rank 0's checkpoint (``work_dir`` of the
    other ranks links it, see `cowvla.stages.pipeline`). With ``perf.shard="fsdp2"`` and several
    ranks the model is sharded in place and stays so: save it with `sharding.full_state_dict`.
    ``perf`` is the config's ``perf`` node (``shard``, ``cpu_bf16``, ``prefetch``); the decoder's ``attention`` and
    ``compile`` act where it is built, not here.
    """
    seed_everything(seed)
    model.to(device)
    sharded = perf.shard == "fsdp2" and world.distributed
    if sharded:
        if adversary is not None:
            raise ValueError("shard=fsdp2 does not shard an adversary; only the VLA stages shard")
        sharding.shard(model)  # before the optimizer: it replaces the parameters with their shards
    # The adversary may live inside the model (a loss module); it has its own optimizer.
    adversary_params = {id(p) for p in adversary.module.parameters()} if adversary is not None else set()
    params = [p for p in model.parameters() if p.requires_grad and id(p) not in adversary_params]
    optimizer = torch.optim.AdamW(params, lr=optim.lr, weight_decay=optim.weight_decay)
    scheduler = warmup_cosine(optimizer, optim.warmup_steps, optim.steps)
    modules, optimizers, schedulers = {"model": model}, {"model": optimizer}, {"model": scheduler}
    if sharded:  # checkpoints hold the full state, gathered from the shards
        modules, optimizers = {"model": sharding.FullModel(model)}, {"model": sharding.FullOptimizer(model, optimizer)}
    if adversary is not None:
        adversary.module.to(device)
        modules["adversary"] = adversary.module
        optimizers["adversary"] = torch.optim.AdamW(adversary.module.parameters(), lr=adversary.lr, betas=(0.5, 0.9))
    losses = _Losses(model)
    if world.distributed and not sharded:  # gradients are all-reduced only when the forward goes through DDP
        # Unused parameters are real here: a latent head with weight 0, a stem without images.
        losses = torch.nn.parallel.DistributedDataParallel(
            losses, device_ids=[device.index] if device.type == "cuda" else None, find_unused_parameters=True)
    order = BatchOrder(dataset_size, optim.batch_size, seed, world.rank, world.size)
    ckpt = work_dir / "checkpoints" / CHECKPOINT_NAME
    start = load_checkpoint(ckpt, modules, optimizers, schedulers) if ckpt.is_file() else 0
    earlier_seconds = checkpoint_seconds(ckpt) if start else 0.0  # steps after it were lost and are redone
    if start and world.main:
        print(f"[{desc}] resuming from checkpoint at step {start}", file=sys.stderr)
    autocast = training_autocast(device, perf.cpu_bf16)
    bar = tqdm(range(start, optim.steps), desc=desc, initial=start, total=optim.steps,
               disable=not world.main, dynamic_ncols=True, leave=False)
    batches = _batches(lambda step: _to_device(make_batch(order.draw(step)), device), start, optim.steps,
                       perf.prefetch)
    samples = tokens = 0
    began = time.perf_counter()
    step_seconds: list[float] = []
    metrics: dict[str, float] = {}
    model.train()
    for step in bar:
        step_began = time.perf_counter()
        batch = next(batches)
        metrics = train_step(losses, batch, params, optimizer, scheduler, optim.grad_clip, step, autocast,
                             f"{desc}: {{}} at step {step}; stopped, last good checkpoint kept at {ckpt}")
        if adversary is not None:
            with autocast:
                adv = adversary.losses(batch, step)
            if adv is not None:
                adv_loss, adv_metrics = adv
                optimizers["adversary"].zero_grad(set_to_none=True)
                adv_loss.backward()
                optimizers["adversary"].step()
                metrics.update(adv_metrics)
        samples += _batch_len(batch) * world.size
        tokens += int(batch.get("num_tokens", 0)) * world.size
        step_seconds.append(time.perf_counter() - step_began)
        elapsed = time.perf_counter() - began
        bar.set_postfix(loss=f"{metrics['loss']:.4f}", sps=f"{samples / elapsed:.1f}")
        done = step + 1
        if done % optim.log_every == 0 or done == optim.steps:
            loss = mean(metrics["loss"], world)  # the global batch's loss: every rank takes part
            if world.main:
                tracker.log({**metrics, "loss": loss, "lr": scheduler.get_last_lr()[0], "samples_per_s": samples / elapsed,
                             "tokens_per_s": tokens / elapsed, "peak_memory_gb": peak_memory_gb(device)}, step=done)
        if done % optim.ckpt_every == 0 and done < optim.steps and (world.main or sharded):
            state = training_state(done, modules, optimizers, schedulers,  # sharded: every rank gathers
                                   seconds=earlier_seconds + time.perf_counter() - began)
            if world.main:
                write_checkpoint(ckpt, state)
                if on_checkpoint is not None:
                    on_checkpoint(done)
    bar.close()
    if metrics:
        metrics["loss"] = mean(metrics["loss"], world)
    elapsed = max(time.perf_counter() - began, 1e-9)
    return TrainResult(
        steps=optim.steps,
        resumed_from=start,
        final_metrics=metrics,
        samples_per_s=samples / elapsed,
        tokens_per_s=tokens / elapsed,
        peak_memory_gb=peak_memory_gb(device),
        seconds=elapsed,
        total_seconds=earlier_seconds + elapsed,
        step_seconds=step_seconds,
    )


def train_step(losses: torch.nn.Module, batch: Batch, params: list[torch.Tensor], optimizer: torch.optim.Optimizer,
               scheduler: Any, grad_clip: float, step: int, autocast: Any, failure: str) -> dict[str, float]:
    """One optimizer step: forward (under ``autocast``), finiteness guard, backward, clip, AdamW, schedule.

    Returns the step's metrics (``loss``, the model's own, ``grad_norm``); raises
    `NonFiniteLossError` with ``failure`` (a format string for the bad value) before any
    weight changes when the loss or the gradient norm is NaN/Inf.
    """
    with autocast:
        loss, metrics = losses(batch, step)
    if not torch.isfinite(loss):
        raise NonFiniteLossError(failure.format(f"loss became {loss.item()}"))
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    grad_norm = torch.nn.utils.clip_grad_norm_(params, grad_clip)
    if hasattr(grad_norm, "full_tensor"):  # sharded parameters: a DTensor, the same on every rank
        grad_norm = grad_norm.full_tensor()
    if not torch.isfinite(grad_norm):
        raise NonFiniteLossError(failure.format(f"gradient norm became {grad_norm.item()}"))
    optimizer.step()
    scheduler.step()
    return {"loss": loss.item(), **metrics, "grad_norm": grad_norm.item()}


def _batches(make: Callable[[int], Batch], start: int, stop: int, prefetch: bool):
    """The batches of steps ``start..stop-1`` in order; with ``prefetch`` made one step ahead on a thread."""
    if not prefetch:
        return (make(step) for step in range(start, stop))
    ready: queue.Queue = queue.Queue(maxsize=1)

    def produce() -> None:
        for step in range(start, stop):
            try:
                ready.put((make(step), None))
            except Exception as exc:  # handed to the training thread, which raises it
                ready.put((None, exc))
                return

    def consume():
        for _ in range(start, stop):
            batch, exc = ready.get()
            if exc is not None:
                raise exc
            yield batch

    threading.Thread(target=produce, daemon=True).start()
    return consume()


class _Losses(torch.nn.Module):
    """Routes ``forward`` to the model's ``training_losses`` so DDP can wrap it."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model

    def forward(self, batch: Batch, step: int):
        return self.model.training_losses(batch, step)


def _batch_len(batch: Batch) -> int:
    for value in batch.values():
        if torch.is_tensor(value) and value.dim() > 0:
            return int(value.shape[0])
    return 0
