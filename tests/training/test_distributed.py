"""Two CPU ranks under torchrun (gloo) train the VLA stages as one process does (slow tier).

The same smoke chain is built once in this process, then its pre-training and fine-tuning are
rebuilt by ``torchrun --nproc_per_node=2 -m cowvla train`` at the same global batch. Rank 0
alone builds and writes; both ranks train with DDP. Tolerance: each rank's loss is the mean over
its own half of the batch's supervised tokens, so the mean over ranks differs from the one
process's token-weighted mean by the halves' token counts: 0.2 % on this chain; 1 % is allowed.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline

pytestmark = pytest.mark.slow
STAGES = ("pretrain", "finetune")
TOLERANCE = 0.01


def _losses(root: Path, stage: str, key: str) -> list[tuple[int, float]]:
    """The logged (step, loss) of the latest run of ``stage`` with ``key``."""
    runs = sorted(p for p in (root / "runs").iterdir() if f"-{stage}-{key[:8]}-" in p.name)
    rows = [json.loads(line) for line in (runs[-1] / "metrics.jsonl").read_text().splitlines()]
    return [(r["step"], r["loss"]) for r in rows if "loss" in r]


def test_two_gloo_ranks_follow_the_one_process_loss_curve(tmp_path):
    overrides = ["ablation=motion_cot", "preset=smoke", "tracker=none", "threads=1", "device=cpu", f"paths.root={tmp_path}"]
    single = run_pipeline(compose(overrides), target="finetune", log=lambda line: None)
    before = {s: (single[s].artifact.manifest, _losses(tmp_path, s, single[s].key)) for s in STAGES}

    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_SILENT": "true"}
    done = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
                           "-m", "cowvla", "train", *overrides, "stages.force=[pretrain,finetune]"],
                          capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "[ran   ] pretrain" in done.stdout and "[ran   ] finetune" in done.stdout
    assert "[reused] lme" in done.stdout  # upstream read, not rebuilt
    assert done.stdout.count("cowvla train: ablation=motion_cot") == 1  # rank 0 alone prints

    for stage in STAGES:
        manifest, curve = before[stage]
        rebuilt = single[stage].artifact.manifest  # the same folder, rebuilt by the two ranks
        assert rebuilt["created"] >= manifest["created"] and rebuilt["files"].keys() == manifest["files"].keys()
        assert rebuilt["config"] == manifest["config"] and rebuilt["inputs"] == manifest["inputs"]
        assert rebuilt["metrics"]["samples_seen"] == manifest["metrics"]["samples_seen"]
        ddp = _losses(tmp_path, stage, single[stage].key)
        assert [s for s, _ in ddp] == [s for s, _ in curve]
        for (step, one), (_, two) in zip(curve, ddp):
            assert two == pytest.approx(one, rel=TOLERANCE), f"{stage} step {step}"
        # only rank 0 tracks: the one process's run and one run of the two ranks
        assert len([p for p in (tmp_path / "runs").iterdir() if f"-{stage}-{single[stage].key[:8]}-" in p.name]) == 2
