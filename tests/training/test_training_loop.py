"""The shared training loop: deterministic batches, checkpoint/resume, the NaN guard."""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from safetensors.torch import load_file

from cowvla.config.compose import compose
from cowvla.errors import NonFiniteLossError, StorageError
from cowvla.training.batches import BatchOrder
from cowvla.training.checkpoint import CHECKPOINT_NAME, checkpoint_seconds, checkpoint_step, save_checkpoint
from cowvla.training.loop import train


class _Regression(torch.nn.Module):
    """A tiny model with the stage contract: training_losses(batch, step) -> (loss, metrics)."""

    def __init__(self, poison_at: int | None = None):
        super().__init__()
        self.net = torch.nn.Sequential(torch.nn.Linear(4, 16), torch.nn.Dropout(0.1), torch.nn.Linear(16, 1))
        self.poison_at = poison_at

    def training_losses(self, batch, step):
        loss = torch.nn.functional.mse_loss(self.net(batch["x"]).squeeze(-1), batch["y"])
        if self.poison_at is not None and step >= self.poison_at:
            loss = loss * float("nan")
        return loss, {"mse": loss.item()}


class _Tracker:
    def __init__(self):
        self.rows = []

    def log(self, metrics, step=None):
        self.rows.append((step, metrics))


_X = torch.randn(64, 4, generator=torch.Generator().manual_seed(0))
_Y = _X @ torch.tensor([1.0, -2.0, 0.5, 0.0])


def _make_batch(draw):
    idx = torch.as_tensor(draw.indices)
    return {"x": _X[idx], "y": _Y[idx]}


PERF = compose([]).perf  # the shipped speed switches: every one off


def _optim(steps=20, ckpt_every=5):
    return SimpleNamespace(steps=steps, batch_size=8, lr=1e-2, weight_decay=0.0, warmup_steps=2,
                           grad_clip=1.0, ckpt_every=ckpt_every, log_every=5)


def test_batch_order_is_a_function_of_seed_and_step():
    a, b = BatchOrder(10, 4, seed=3), BatchOrder(10, 4, seed=3)
    assert np.array_equal(a.draw(7).indices, b.draw(7).indices)
    draws = [a.draw(s) for s in range(5)]  # 20 items: two passes over the 10
    indices, passes = np.concatenate([d.indices for d in draws]), np.concatenate([d.passes for d in draws])
    assert sorted(indices[:10].tolist()) == list(range(10))  # each item once per pass
    assert passes.tolist() == [0] * 10 + [1] * 10
    ranks = [BatchOrder(10, 4, seed=3, rank=r, world_size=2).draw(2) for r in range(2)]
    by_item = lambda ds: sorted(zip(np.concatenate([d.indices for d in ds]).tolist(),
                                    np.concatenate([d.passes for d in ds]).tolist()))
    assert by_item(ranks) == by_item([a.draw(2)])  # the ranks share the global batch, passes included


def test_loss_decreases_and_metrics_logged(tmp_path: Path):
    tracker = _Tracker()
    model = _Regression()
    result = train(model, _make_batch, 64, _optim(steps=40), tmp_path, tracker, seed=0, perf=PERF)
    assert result.steps == 40 and result.resumed_from == 0
    first, last = tracker.rows[0][1]["loss"], tracker.rows[-1][1]["loss"]
    assert last < first
    assert {"lr", "samples_per_s", "tokens_per_s", "peak_memory_gb", "grad_norm"} <= set(tracker.rows[-1][1])


class _DtypeRecorder(_Regression):
    """Records the dtype its first layer computes in: what autocast did to the forward."""

    def training_losses(self, batch, step):
        self.seen = self.net[0](batch["x"]).dtype
        return super().training_losses(batch, step)


@pytest.mark.parametrize("cpu_bf16, computed", [(False, torch.float32), (True, torch.bfloat16)])
def test_cpu_bf16_runs_the_forward_in_bf16_and_keeps_fp32_weights(tmp_path: Path, cpu_bf16, computed):
    model = _DtypeRecorder()
    result = train(model, _make_batch, 64, _optim(steps=40), tmp_path, _Tracker(), seed=0,
                   perf=OmegaConf.merge(PERF, {"cpu_bf16": cpu_bf16}))
    assert model.seen == computed
    assert all(p.dtype == torch.float32 for p in model.parameters())  # AdamW updates fp32 master weights
    assert result.final_metrics["mse"] < 1.0  # it still learns: the targets' variance is about 5


def test_prefetch_changes_how_fast_not_what_is_trained(tmp_path: Path):
    weights = []
    for prefetch in (False, True):
        torch.manual_seed(0)
        model = _Regression()
        train(model, _make_batch, 64, _optim(), tmp_path / str(prefetch), _Tracker(), seed=0,
              perf=OmegaConf.merge(PERF, {"prefetch": prefetch}))
        weights.append([p.detach().clone() for p in model.parameters()])
    assert all(torch.equal(a, b) for a, b in zip(*weights))


def test_resume_matches_uninterrupted_run(tmp_path: Path):
    torch.manual_seed(0)
    full = _Regression()
    train(full, _make_batch, 64, _optim(), tmp_path / "full", _Tracker(), seed=1, perf=PERF)

    class _Killed(Exception):
        pass

    def kill_after_checkpoint(step):
        if step == 10:
            raise _Killed

    torch.manual_seed(0)
    interrupted = _Regression()
    with pytest.raises(_Killed):
        train(interrupted, _make_batch, 64, _optim(), tmp_path / "resumed", _Tracker(), seed=1, perf=PERF,
              on_checkpoint=kill_after_checkpoint)
    before = checkpoint_seconds(tmp_path / "resumed" / "checkpoints" / CHECKPOINT_NAME)
    assert before > 0
    torch.manual_seed(123)  # a fresh process would start from other weights: resume must not care
    resumed = _Regression()
    result = train(resumed, _make_batch, 64, _optim(), tmp_path / "resumed", _Tracker(), seed=1, perf=PERF)
    assert result.resumed_from == 10
    # the budget a resumed run reports is every step's, not only this call's
    assert result.total_seconds == pytest.approx(before + result.seconds)
    for p, q in zip(full.parameters(), resumed.parameters()):
        assert torch.equal(p, q)


def test_nan_loss_stops_and_keeps_last_good_checkpoint(tmp_path: Path):
    model = _Regression(poison_at=12)
    with pytest.raises(NonFiniteLossError, match="step 12"):
        train(model, _make_batch, 64, _optim(), tmp_path, _Tracker(), seed=0, perf=PERF)
    ckpt = tmp_path / "checkpoints" / CHECKPOINT_NAME
    assert checkpoint_step(ckpt) == 10
    assert all(torch.isfinite(v).all() for v in load_file(ckpt).values())


def _checkpoint_under_size_limit(folder: Path, limit: int, queue) -> None:
    """In a forked child whose files may not grow past ``limit`` bytes: a small, then a large checkpoint."""
    import resource
    import signal

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead of killing
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    small, large = torch.nn.Linear(4, 4), torch.nn.Linear(256, 256)
    save_checkpoint(folder / CHECKPOINT_NAME, 1, {"model": small}, {}, {})
    try:
        save_checkpoint(folder / CHECKPOINT_NAME, 2, {"model": large}, {}, {})
        queue.put("saved")
    except StorageError as exc:
        queue.put(str(exc))


def test_a_checkpoint_write_that_runs_out_of_room_keeps_the_previous_one(tmp_path: Path):
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_checkpoint_under_size_limit, args=(tmp_path, 64_000, queue))
    child.start()
    message = queue.get(timeout=60)
    child.join(timeout=60)
    assert "\n" not in message and "writing the step-2 checkpoint failed" in message and "File too large" in message
    assert checkpoint_step(tmp_path / CHECKPOINT_NAME) == 1  # the previous checkpoint, intact
    assert sorted(p.name for p in tmp_path.iterdir()) == [CHECKPOINT_NAME]  # no temporary file left
