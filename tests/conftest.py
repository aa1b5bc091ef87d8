"""Shared fixtures: real configs composed through Hydra with the tiny `smoke` preset."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]

# What every smoke run starts from: the tiny preset, no tracker, the CPU. Tests add their own overrides.
SMOKE = ("preset=smoke", "tracker=none", "device=cpu")

# Two cores on CI: one torch thread per test process keeps runs deterministic and fair.
torch.set_num_threads(1)
os.environ.setdefault("WANDB_SILENT", "true")


@pytest.fixture(autouse=True)
def _no_inherited_wandb_service():
    """Once a W&B run starts in this process, wandb publishes its service in ``WANDB_SERVICE``; a
    ``cowvla`` subprocess would then attach to this process's service instead of starting its own
    (and a test of W&B failing to start would see it start)."""
    os.environ.pop("WANDB_SERVICE", None)


@pytest.fixture
def smoke_overrides(tmp_path: Path) -> list[str]:
    """Overrides that put every artifact and run of a test under its own tmp dir."""
    return [*SMOKE, f"paths.root={tmp_path}"]


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 600, env: dict | None = None) -> subprocess.CompletedProcess:
    """Run the real ``cowvla`` entry point in a subprocess."""
    full_env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_SILENT": "true", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "cowvla.cli", *args],
        cwd=cwd or REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=full_env,
    )
