"""What a training step costs, measured: step time, tokens, padding, FLOPs, memory, matmul peak.

The pieces `cowvla bench train` puts side by side in one process:

- `matmul_peak`: the machine's dense-matmul FLOP/s in the training dtype (fp32 on CPU, bf16
  on GPU), the denominator of model FLOP utilisation;
- `decoder_flops`: model FLOPs of one VLA training step, counted from the decoder's shapes and
  the batch (`FLOP_METHOD` says how);
- `bare_loop`: the same model, batches, AdamW and loss in a plain PyTorch loop, the reference
  for the framework's overhead;
- `PeakMemory`: peak RSS (CPU, reset per measurement) or CUDA peak allocation.
"""

from __future__ import annotations

import ctypes
import gc
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch

from cowvla.models.vla.config import LOSS_GROUPS
from cowvla.models.vla.decoder import IGNORE_INDEX, VLADecoder

BENCH_FILE = "bench_train.json"  # what `cowvla bench train` writes in its run folder
FLOP_METHOD = (
    "3 x forward (backward = 2 x forward); forward per row of n real tokens = 2 x n x (q,k,v,o + SwiGLU "
    "weights of every layer) + 4 x layers x n^2 x hidden (QK^T and AV, the full square) + 2 x hidden x vocab "
    "at each supervised position (the LM head runs only there) + the latent head at Q + the conv stem "
    "(torch FlopCounterMode); padding, embeddings, norms, softmax and the optimizer not counted"
)


def matmul_peak(device: torch.device, size: int | None = None, repeats: int = 10) -> dict:
    """Best-of-``repeats`` FLOP/s of a ``size`` x ``size`` matmul in the training dtype (size
    1024 on CPU, 8192 on GPU: large enough to reach the units' peak, small enough to be quick)."""
    dtype = torch.bfloat16 if device.type == "cuda" else torch.float32
    size = size or (8192 if device.type == "cuda" else 1024)
    a = torch.randn(size, size, device=device, dtype=dtype)
    b = torch.randn(size, size, device=device, dtype=dtype)
    best = float("inf")
    for _ in range(repeats + 1):  # the first call warms caches and kernels
        _sync(device)
        began = time.perf_counter()
        a @ b
        _sync(device)
        best = min(best, time.perf_counter() - began)
    return {"flops_per_s": 2 * size**3 / best, "dtype": str(dtype).removeprefix("torch."), "size": size,
            "threads": torch.get_num_threads()}


def decoder_flops(model: VLADecoder, batch: dict) -> float:
    """Model FLOPs of one training step of ``model`` on ``batch`` (see `FLOP_METHOD`)."""
    lm = model.lm.config
    hidden, layers = lm.hidden_size, lm.num_hidden_layers
    kv = hidden // lm.num_attention_heads * lm.num_key_value_heads
    per_token = layers * (2 * hidden * hidden + 2 * hidden * kv + 3 * hidden * lm.intermediate_size)
    lengths = batch["attention_mask"].sum(1).double()  # (B,)
    forward = 2 * per_token * lengths.sum() + 4 * layers * hidden * (lengths**2).sum()
    weights = [0.0] + [model.config.group_weights.get(name, 0.0) for name in LOSS_GROUPS[1:]]
    positive = torch.tensor([w > 0 for w in weights])
    labels, groups = batch["labels"][:, 1:].cpu(), batch["loss_groups"][:, 1:].cpu()
    supervised = ((labels != IGNORE_INDEX) & positive[groups]).sum()
    forward += 2 * hidden * model.lm_head.weight.shape[0] * supervised
    if model.config.latent_weight > 0 and "latent_target" in batch:
        head = sum(p.numel() for n, p in model.latent_head.named_parameters() if n.endswith("weight"))
        forward += 2 * head * int((batch["input_ids"] == model.layout.motion_query_id).sum())
    if model.visual_stem is not None and "images" in batch:
        from torch.utils.flop_counter import FlopCounterMode

        images = batch["images"]
        with torch.no_grad(), FlopCounterMode(display=False) as counter:
            model.visual_stem(images.flatten(0, 1).to(model.motion_query.dtype))
        forward += counter.get_total_flops()
    return float(3 * forward)


def real_tokens(batch: dict) -> tuple[int, int]:
    """(tokens, padded slots) of a batch: ``attention_mask`` ones, and B x L."""
    mask = batch["attention_mask"]
    return int(mask.sum()), int(mask.numel())


def bare_loop(model: torch.nn.Module, batches: list[dict], lr: float, weight_decay: float, grad_clip: float,
              device: torch.device) -> list[float]:
    """Seconds of each step of a plain loop: forward → loss → backward → clip → AdamW, nothing else.

    ``model`` has the training loop's contract (``training_losses(batch, step) -> (loss, metrics)``);
    ``batches`` are already collated and on ``device``.
    """
    model.to(device).train()
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=lr, weight_decay=weight_decay)
    autocast = torch.autocast("cuda", dtype=torch.bfloat16) if device.type == "cuda" else torch.autocast("cpu", enabled=False)
    seconds = []
    for step, batch in enumerate(batches):
        _sync(device)
        began = time.perf_counter()
        with autocast:
            loss, _ = model.training_losses(batch, step)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, grad_clip)
        optimizer.step()
        _sync(device)
        seconds.append(time.perf_counter() - began)
    return seconds


def median_after(seconds: list[float], warmup: int) -> float:
    timed = seconds[warmup:]
    if not timed:
        raise ValueError(f"no timed steps: {len(seconds)} steps, {warmup} of them warm-up")
    return statistics.median(timed)


class PeakMemory:
    """Peak memory of what runs between `reset` and `read`, in GiB.

    On CPU the kernel's peak RSS of this process (VmHWM), reset by writing 5 to
    ``/proc/self/clear_refs`` (Linux ≥ 4.0), so several measurements in one process stay apart;
    ``base`` is the RSS at the reset (data and code already resident). Freed heap is handed back
    to the kernel first (glibc ``malloc_trim``): memory an earlier measurement freed but the
    allocator kept would otherwise be reused without raising the RSS. On GPU the CUDA peak
    allocation, reset by `torch.cuda.reset_peak_memory_stats`.
    """

    def __init__(self, device: torch.device):
        self.device, self.base = device, 0.0

    def reset(self) -> None:
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
            torch.cuda.reset_peak_memory_stats(self.device)
            self.base = torch.cuda.memory_allocated(self.device) / 2**30
            return
        gc.collect()
        ctypes.CDLL("libc.so.6").malloc_trim(0)
        Path("/proc/self/clear_refs").write_text("5")
        self.base = _status_kib("VmRSS") / 2**20

    def read(self) -> float:
        if self.device.type == "cuda":
            return torch.cuda.max_memory_allocated(self.device) / 2**30
        return _status_kib("VmHWM") / 2**20


def profile_top(run: Callable[[], None], steps: int, rows: int = 8) -> list[dict]:
    """The top operators by self CPU time, per step, of ``run()`` (which runs ``steps`` training steps)."""
    from torch.profiler import ProfilerActivity, profile

    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if torch.cuda.is_available() else [])
    with profile(activities=activities) as prof:
        run()
    events = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in events) or 1
    return [{"op": e.key, "self_cpu_ms": e.self_cpu_time_total / 1e3 / steps, "share": e.self_cpu_time_total / total,
             "calls": e.count // steps} for e in events[:rows]]


def _status_kib(field: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"/proc/self/status has no {field} line")


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)
