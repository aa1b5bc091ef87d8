"""End to end through the CLI: the smoke chain, reuse, selective rebuild, W&B offline, resume.

Slow tier (``-m slow``): each test runs real ``cowvla train`` subprocesses on the smoke preset.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
import torch
from safetensors.torch import load_file

from cowvla.training.checkpoint import CHECKPOINT_NAME, checkpoint_step
from tests.conftest import REPO, SMOKE, run_cli

pytestmark = pytest.mark.slow
MOTION_COT = [*SMOKE, "+ablation=motion_cot"]


def _stage_lines(stdout: str) -> dict[str, str]:
    """stage -> 'ran' | 'reused' from the pipeline's per-stage lines."""
    out = {}
    for line in stdout.splitlines():
        if line.startswith("[ran") or line.startswith("[reused"):
            status, stage = line[1:].split("]")[0].strip(), line.split("]")[1].split()[0]
            out[stage] = status
    return out


def test_smoke_chain_then_reuse_then_finetune_change(tmp_path: Path):
    # W&B offline in place of SMOKE's tracker=none: the test reads back what W&B wrote.
    with_wandb = [o for o in MOTION_COT if o != "tracker=none"]
    first = run_cli("train", *with_wandb, f"paths.root={tmp_path}", "tracker=wandb_offline", timeout=300)
    assert first.returncode == 0, first.stderr[-3000:]
    assert _stage_lines(first.stdout) == {s: "ran" for s in ("data", "vq", "fast", "lme", "latents/pretrain", "pretrain",
                                                           "latents/finetune", "finetune", "eval", "state_bc", "pixel_bc")}
    table_head = next(line for line in first.stdout.splitlines() if "(checkpoint)" in line)
    assert table_head.split() == ["success", "motion_cot", "(checkpoint)", "scripted", "expert_chunks", "random",
                                  "state_bc", "pixel_bc"]
    ladder = json.loads((tmp_path / "summaries" / "default" / "motion_cot.json").read_text())["policies"]
    assert set(ladder) == {"motion_cot (checkpoint)", "scripted", "expert_chunks", "random", "state_bc", "pixel_bc"}
    assert ladder["pixel_bc"]["budget"]["pixel_bc"]["steps"] == 4 and ladder["state_bc"]["budget"]["state_bc"]["train_seconds"] > 0
    finetune = ladder["motion_cot (checkpoint)"]["budget"]["finetune"]
    assert finetune["samples_seen"] == finetune["steps"] * 4 and set(ladder["scripted"]["budget"]) == set()
    assert "  motion_cot finetune: " in first.stdout and "  pixel_bc: 4 steps, " in first.stdout
    # Known answers: the scripted expert solves every evaluation state (tests/envs), and the
    # average row pools the suites' episodes.
    expert = ladder["scripted"]["summary"]["average"]
    assert expert["success"] == 1.0 and expert["progress"]["mean"] == 1.0
    summary = ladder["motion_cot (checkpoint)"]["summary"]
    assert set(summary["suites"]) == {"spatial", "object", "goal", "long"}
    assert all(s["n"] == 10 for s in summary["suites"].values())
    assert summary["average"]["successes"] == sum(s["successes"] for s in summary["suites"].values())
    assert next((tmp_path / "artifacts" / "finetune").glob("*/model/model.safetensors")).is_file()
    curve = pd.read_csv(next((tmp_path / "artifacts" / "finetune").glob("*/learning_curve.csv")))
    assert curve.step.tolist() == [2, 4] and (curve.n == 40).all()  # every 2 steps, one state per task
    # The last point is the trained decoder on the first evaluation state of every task, which is
    # what the eval stage scores (eval.episodes_per_task=1): greedy decoding gives the same number.
    assert curve.success.iloc[-1] == summary["average"]["success"]

    # W&B offline: one run per executed stage, read back from the run directory.
    runs = sorted((tmp_path / "runs").glob("*-finetune-*"))
    assert len(runs) == 1
    assert {p.name.split("-")[2] for p in (tmp_path / "runs").iterdir()} == {
        "data", "vq", "fast", "lme", "latents", "pretrain", "finetune", "eval", "state_bc", "pixel_bc"}
    wandb_dir = next(runs[0].glob("wandb/offline-run-*"))
    summary_rec, records = _wandb_records(wandb_dir)
    run_record = next(r["run"] for r in records if r.get("type") == "run")
    assert run_record["run_group"] == "default" and run_record["job_type"] == "finetune"
    assert set(summary_rec["tags"]) == {"motion_cot", "tabletop", "smoke"}
    assert summary_rec["config"]["finetune"]["lambda1"] == 0.1 and summary_rec["config"]["ablation"] == "motion_cot"
    local_summary = json.loads((runs[0] / "summary.json").read_text())
    assert summary_rec["summary"]["samples"] == local_summary["samples"] > 0
    assert summary_rec["state"] == "finished"
    info = json.loads((runs[0] / "run.json").read_text())
    assert info["stage"] == "finetune" and info["group"] == "default" and info["status"] == "finished"
    assert (runs[0] / "metrics.jsonl").read_text().strip()

    probes = run_cli("analyze", "policy-probes", "device=cpu", f"paths.root={tmp_path}", "tracker=none",
                     "analysis.probe_episodes=1", timeout=300)
    assert probes.returncode == 0, probes.stderr[-3000:]
    table = pd.read_csv(tmp_path / "analysis" / "policy-probes" / "policy_probes.csv")
    assert set(table["features"]) == {"decision state", "VQ one-hot"} and len(table) == 8 and (table["n_test"] > 0).all()

    second = run_cli("train", *MOTION_COT, f"paths.root={tmp_path}", timeout=300)
    assert second.returncode == 0, second.stderr[-3000:]
    assert set(_stage_lines(second.stdout).values()) == {"reused"}

    third = run_cli("train", *MOTION_COT, f"paths.root={tmp_path}", "finetune.lambda1=1.0", timeout=300)
    assert third.returncode == 0, third.stderr[-3000:]
    stages = _stage_lines(third.stdout)
    assert [s for s, v in stages.items() if v == "ran"] == ["finetune", "eval"]


def _wandb_records(run_dir: Path) -> tuple[dict, list[dict]]:
    """What W&B wrote offline: ``leet inspect --summary --json`` and the raw records."""
    wandb_cli = str(Path(sys.executable).with_name("wandb"))
    summary = subprocess.run([wandb_cli, "leet", "inspect", "--summary", "--json", str(run_dir)],
                             capture_output=True, text=True, timeout=120, check=True)
    raw = subprocess.run([wandb_cli, "leet", "inspect", "--json", str(run_dir)],
                         capture_output=True, text=True, timeout=120, check=True)
    return json.loads(summary.stdout), [json.loads(line) for line in raw.stdout.splitlines() if line.strip()]


def _train(root: Path, extra: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cowvla.cli", "train", *MOTION_COT, f"paths.root={root}", *extra],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})


def test_sigkill_during_pretrain_resumes_to_identical_weights(tmp_path: Path):
    long_pretrain = ["pretrain.optim.steps=60", "pretrain.optim.ckpt_every=10", "eval.episodes_per_task=1"]
    proc = _train(tmp_path / "killed", long_pretrain)
    checkpoint_glob = f"artifacts/pretrain/.work-*/checkpoints/{CHECKPOINT_NAME}"
    deadline = time.time() + 240
    while time.time() < deadline and not list((tmp_path / "killed").glob(checkpoint_glob)):
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.2)
    ckpt = next((tmp_path / "killed").glob(checkpoint_glob))
    while checkpoint_step(ckpt) < 20 and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = checkpoint_step(ckpt)
    assert 10 <= killed_at < 60

    resumed = run_cli("train", *MOTION_COT, f"paths.root={tmp_path / 'killed'}", *long_pretrain, timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming from checkpoint at step" in resumed.stderr
    fresh = run_cli("train", *MOTION_COT, f"paths.root={tmp_path / 'fresh'}", *long_pretrain, timeout=300)
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    a = load_file(next((tmp_path / "killed").glob("artifacts/pretrain/*/model/model.safetensors")))
    b = load_file(next((tmp_path / "fresh").glob("artifacts/pretrain/*/model/model.safetensors")))
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a)
