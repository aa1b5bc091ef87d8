"""Nothing we load can run code: checkpoints are safetensors + JSON, and no source unpickles."""

from __future__ import annotations

import ast
import pickle
import random
from pathlib import Path

import numpy as np
import pytest
import torch

from cowvla.errors import UserError
from cowvla.training.checkpoint import CHECKPOINT_NAME, checkpoint_step, load_checkpoint, save_checkpoint
from cowvla.training.loop import warmup_cosine
from tests.conftest import REPO


def _trained_state(seed: int):
    torch.manual_seed(seed)
    model = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.Linear(4, 2))
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-2, betas=(0.5, 0.9))
    scheduler = warmup_cosine(optimizer, 2, 10)
    for _ in range(3):
        optimizer.zero_grad()
        model(torch.randn(5, 3)).square().mean().backward()
        optimizer.step()
        scheduler.step()
    return model, optimizer, scheduler


def test_checkpoint_round_trip_restores_weights_optimizer_scheduler_and_every_rng(tmp_path: Path):
    model, optimizer, scheduler = _trained_state(0)
    random.seed(1), np.random.seed(2), torch.manual_seed(3)
    path = tmp_path / CHECKPOINT_NAME
    save_checkpoint(path, 7, {"model": model}, {"model": optimizer}, {"model": scheduler})
    expected = (random.random(), np.random.rand(), torch.rand(1))

    other, other_opt, other_sched = _trained_state(99)
    random.seed(5), np.random.seed(5), torch.manual_seed(5)
    assert load_checkpoint(path, {"model": other}, {"model": other_opt}, {"model": other_sched}) == 7
    assert checkpoint_step(path) == 7
    assert (random.random(), np.random.rand()) == expected[:2] and torch.equal(torch.rand(1), expected[2])
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), other.state_dict().values()))
    assert other_opt.param_groups[0]["betas"] == (0.5, 0.9) and other_sched.state_dict() == scheduler.state_dict()
    for a, b in zip(optimizer.state.values(), other_opt.state.values()):
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


class _Payload:
    """Unpickling this writes a file: proof that code ran."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "code ran"))


def test_a_pickled_checkpoint_is_refused_with_one_line_and_runs_nothing(tmp_path: Path):
    marker = tmp_path / "pwned"
    path = tmp_path / CHECKPOINT_NAME
    path.write_bytes(pickle.dumps({"step": 3, "payload": _Payload(marker)}))
    model, optimizer, scheduler = _trained_state(0)
    with pytest.raises(UserError) as refused:
        load_checkpoint(path, {"model": model}, {"model": optimizer}, {"model": scheduler})
    message = str(refused.value)
    assert "\n" not in message and str(path) in message and "pickled checkpoints are refused" in message
    assert not marker.exists()


def _calls(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            yield node, ast.unparse(node.func), {k.arg: ast.unparse(k.value) for k in node.keywords}


def test_no_source_file_unpickles():
    """torch.load only with weights_only=True, np.load never with allow_pickle=True, no pickle module."""
    offenders = []
    for path in sorted([*(REPO / "cowvla").rglob("*.py"), *(REPO / "analysis").rglob("*.py")]):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                offenders += [f"{path}: imports {n}" for n in names if n.split(".")[0] in ("pickle", "dill", "cloudpickle")]
        for call, func, keywords in _calls(tree):
            if func.endswith("torch.load") and keywords.get("weights_only") != "True":
                offenders.append(f"{path}:{call.lineno}: torch.load without weights_only=True")
            if func.endswith("np.load") and keywords.get("allow_pickle") == "True":
                offenders.append(f"{path}:{call.lineno}: np.load(allow_pickle=True)")
            if func.endswith(("read_pickle", "joblib.load")):
                offenders.append(f"{path}:{call.lineno}: {func}")
    assert offenders == []
