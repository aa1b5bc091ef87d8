"""Two CPU ranks under torchrun (gloo) train the VLA stages as one process does (slow tier).

The same smoke chain is built once in this process, then its pre-training and fine-tuning are
rebuilt by ``torchrun --nproc_per_node=2 -m cowvla train`` at the same global batch. Rank 0
alone builds and writes; both ranks train, with DDP or with FSDP2 (``perf.shard=fsdp2``).
Tolerance: each rank's loss is the mean over its own half of the batch's supervised tokens, so
the mean over ranks differs from the one process's token-weighted mean by the halves' token
counts: up to 0.7 % on this chain (FSDP2's curve is DDP's to the 4th decimal); 1 % is allowed.
A job killed after a checkpoint resumes from it.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from safetensors.torch import load_file

from cowvla.config.compose import compose
from cowvla.models.pretrained import WEIGHTS_NAME
from cowvla.stages.base import MODEL_DIR
from cowvla.stages.pipeline import plan_keys, run_pipeline, store_for
from cowvla.stages.vla_common import load_decoder
from cowvla.training.checkpoint import CHECKPOINT_NAME, checkpoint_step
from tests.conftest import SMOKE

pytestmark = pytest.mark.slow
STAGES = ("pretrain", "finetune")
TOLERANCE = 0.01
MOTION_COT = [*SMOKE, "ablation=motion_cot", "threads=1"]


ENV = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_SILENT": "true"}


def _torchrun(overrides: list[str]) -> list[str]:
    """The command that trains ``overrides`` on two gloo ranks."""
    return [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2",
            "-m", "cowvla", "train", *overrides]


def _losses(root: Path, stage: str, key: str) -> list[tuple[int, float]]:
    """The logged (step, loss) of the latest run of ``stage`` with ``key``."""
    runs = sorted(p for p in (root / "runs").iterdir() if f"-{stage}-{key[:8]}-" in p.name)
    rows = [json.loads(line) for line in (runs[-1] / "metrics.jsonl").read_text().splitlines()]
    return [(r["step"], r["loss"]) for r in rows if "loss" in r]


def _assert_same_curve(one: list[tuple[int, float]], two: list[tuple[int, float]], stage: str) -> None:
    assert [s for s, _ in two] == [s for s, _ in one]
    for (step, a), (_, b) in zip(one, two):
        assert b == pytest.approx(a, rel=TOLERANCE), f"{stage} step {step}"


def test_two_gloo_ranks_follow_the_one_process_loss_curve(tmp_path):
    overrides = [*MOTION_COT, f"paths.root={tmp_path}"]
    single = run_pipeline(compose(overrides), target="finetune", log=lambda line: None)
    before = {s: (single[s].artifact.manifest, _losses(tmp_path, s, single[s].key)) for s in STAGES}

    done = subprocess.run(_torchrun([*overrides, "stages.force=[pretrain,finetune]"]),
                          capture_output=True, text=True, timeout=300, env=ENV, cwd=tmp_path)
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
        _assert_same_curve(curve, _losses(tmp_path, stage, single[stage].key), stage)
        # only rank 0 tracks: the one process's run and one run of the two ranks
        assert len([p for p in (tmp_path / "runs").iterdir() if f"-{stage}-{single[stage].key[:8]}-" in p.name]) == 2


def test_fsdp2_ranks_follow_the_one_process_loss_curve_and_save_a_plain_decoder(tmp_path):
    # The learning curve runs on rank 0 alone, which a sharded decoder cannot (refused): off in both runs.
    overrides = [*MOTION_COT, f"paths.root={tmp_path}", "finetune.curve_every=0"]
    single = run_pipeline(compose(overrides), target="finetune", log=lambda line: None)
    before = {s: (_weights(single[s].artifact.path), _losses(tmp_path, s, single[s].key)) for s in STAGES}

    done = subprocess.run(_torchrun([*overrides, "perf.shard=fsdp2", "stages.force=[pretrain,finetune]"]),
                          capture_output=True, text=True, timeout=300, env=ENV, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "[ran   ] pretrain" in done.stdout and "[ran   ] finetune" in done.stdout

    for stage in STAGES:
        weights, curve = before[stage]
        _assert_same_curve(curve, _losses(tmp_path, stage, single[stage].key), stage)
        sharded = single[stage].artifact.path  # the same folder, rebuilt by the two FSDP2 ranks
        assert _weights(sharded) == weights  # the full state dict: every name, every shape
        load_decoder(sharded)  # loads in one process, without FSDP


def _weights(artifact: Path) -> dict[str, tuple[int, ...]]:
    return {k: tuple(v.shape) for k, v in load_file(artifact / MODEL_DIR / WEIGHTS_NAME).items()}


def _kill(job: subprocess.Popen) -> None:
    """SIGKILL a torchrun job at once, as a crash would: its ranks first (torch elastic starts
    each in its own session, out of torchrun's process group), then torchrun itself."""
    ranks = [int(pid) for f in Path(f"/proc/{job.pid}/task").glob("*/children") for pid in f.read_text().split()]
    for pid in ranks:
        os.killpg(pid, signal.SIGKILL)
    os.killpg(job.pid, signal.SIGKILL)
    job.wait()


@pytest.mark.parametrize("shard", ["none", "fsdp2"])
def test_a_killed_torchrun_job_resumes_from_its_checkpoint(tmp_path, shard):
    overrides = [*MOTION_COT, f"paths.root={tmp_path}", f"perf.shard={shard}", "finetune.curve_every=0",
                 "pretrain.optim.steps=12", "pretrain.optim.ckpt_every=3", "reference.rows=[]"]
    cfg = compose(overrides)
    run_pipeline(cfg, target="latents/pretrain", log=lambda line: None)  # upstream, in this process
    store, key = store_for(cfg), plan_keys(cfg, "pretrain")["pretrain"]
    ckpt = store.work_path("pretrain", key) / "checkpoints" / CHECKPOINT_NAME
    command = _torchrun(overrides)  # the whole chain; the kill comes during pre-training

    job = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV, cwd=tmp_path,
                           start_new_session=True)
    deadline = time.monotonic() + 120
    while not ckpt.is_file() and job.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert job.poll() is None, f"the job ended (exit {job.returncode}) before {ckpt} appeared"
    _kill(job)
    assert ckpt.is_file() and store.get("pretrain", key) is None, "killed after a checkpoint, before the artifact"
    step = checkpoint_step(ckpt)

    done = subprocess.run(command, capture_output=True, text=True, timeout=300, env=ENV, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert 0 < step < 12 and f"[pretrain] resuming from checkpoint at step {step}" in done.stderr
    assert done.stdout.count("[ran   ] pretrain") == 1
    artifact = store.get("pretrain", key)
    assert artifact is not None and artifact.metrics["steps"] == 12 and not artifact.problems(full=True)
    assert [a.key for a in store.artifacts("pretrain")] == [key]
