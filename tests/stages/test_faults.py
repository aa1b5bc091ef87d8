"""Fault injection through real ``cowvla`` subprocesses: kills, commands at once, a full disk, damage, W&B down.

Slow tier (``-m slow``), on the smoke preset with a few more steps where a kill must land
inside a stage. Each test states the fault, checks what happened and that nothing was lost.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from cowvla.artifacts import MANIFEST, file_sha256
from cowvla.cli import main
from cowvla.training.checkpoint import CHECKPOINT_NAME, checkpoint_step
from tests.conftest import REPO, SMOKE, run_cli

pytestmark = pytest.mark.slow
MOTION_COT = [*SMOKE, "+ablation=motion_cot"]
# Long enough that a kill lands inside vq, lme and finetune (no learning curve: its
# evaluations would only slow the kill down).
LONG = ["tokenizer.vq.optim.steps=40", "tokenizer.vq.optim.ckpt_every=5", "lme.optim.steps=40", "lme.optim.ckpt_every=5",
        "finetune.optim.steps=200", "finetune.optim.ckpt_every=20", "finetune.curve_every=0"]
TRAINED = ("vq", "lme", "pretrain", "finetune")


def _file_size_limit(limit: int):
    """A preexec_fn: files may not grow past ``limit`` bytes (the full disk of a small scratch volume)."""
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead of killing
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def _start(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cowvla.cli", *args], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "OMP_NUM_THREADS": "1", "WANDB_SILENT": "true"})


def _kill_when(proc: subprocess.Popen, reached: Callable[[], int | None], what: str,
               timeout: float = 240) -> tuple[int, str]:
    """SIGKILL ``proc`` as soon as ``reached()`` gives a value; returns it and the process's stderr."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        assert proc.poll() is None, f"finished before {what}: {proc.communicate()[1][-3000:]}"
        value = reached()
        if value is not None:
            proc.send_signal(signal.SIGKILL)
            return value, proc.communicate()[1]
        time.sleep(0.1)
    proc.kill()
    raise AssertionError(f"no {what} within {timeout}s")


def _checkpoint_at(root: Path, stage: str, step: int) -> Callable[[], int | None]:
    """The step of ``stage``'s training checkpoint once it is at least ``step``."""
    def reached() -> int | None:
        found = list(root.glob(f"artifacts/{stage}/.work-*/checkpoints/{CHECKPOINT_NAME}"))
        return checkpoint_step(found[0]) if found and checkpoint_step(found[0]) >= step else None
    return reached


def _model_digests(root: Path) -> dict[str, str]:
    return {stage: file_sha256(next((root / "artifacts" / stage).glob("*/model/model.safetensors")))
            for stage in TRAINED}


def _ran(stdout: str) -> list[tuple[str, str]]:
    """(stage, key) of every ``[ran ...]`` line the pipeline printed."""
    return [tuple(line.split("]", 1)[1].split()[:2]) for line in stdout.splitlines() if line.startswith("[ran")]


def test_sigkill_inside_vq_lme_finetune_and_eval_resumes_to_identical_results(tmp_path: Path):
    """Four kills, each followed by a rerun that resumes; the end matches a run never killed."""
    killed, fresh = tmp_path / "killed", tmp_path / "fresh"
    previous = None
    for stage, step, last in (("vq", 10, 40), ("lme", 10, 40), ("finetune", 60, 200)):
        proc = _start("train", *MOTION_COT, *LONG, f"paths.root={killed}")
        at, stderr = _kill_when(proc, _checkpoint_at(killed, stage, step), f"a {stage} checkpoint at step {step}")
        assert step <= at < last
        if previous:  # this process first resumed the stage the previous one was killed in
            assert f"[{previous[0]}] resuming from checkpoint at step {previous[1]}" in stderr
        previous = (stage, at)
    proc = _start("train", *MOTION_COT, *LONG, f"paths.root={killed}")
    _, stderr = _kill_when(proc, lambda: 0 if list(killed.glob("artifacts/eval/.work-*")) else None,
                           "an evaluation in progress")
    assert f"[finetune] resuming from checkpoint at step {previous[1]}" in stderr

    resumed = run_cli("train", *MOTION_COT, *LONG, f"paths.root={killed}", timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert _ran(resumed.stdout)[0][0] == "eval"  # everything up to finetune was kept; eval starts over

    uninterrupted = run_cli("train", *MOTION_COT, *LONG, f"paths.root={fresh}", timeout=300)
    assert uninterrupted.returncode == 0, uninterrupted.stderr[-3000:]
    assert _model_digests(killed) == _model_digests(fresh)
    eval_key = _ran(uninterrupted.stdout)[[s for s, _ in _ran(uninterrupted.stdout)].index("eval")][1]
    summaries = [json.loads((root / "artifacts" / "eval" / eval_key / "summary.json").read_text())["suites"]
                 for root in (killed, fresh)]
    assert summaries[0] == summaries[1]
    assert not list(killed.glob("artifacts/*/.work-*"))  # no half-built artifact left behind


def test_trains_at_once_on_one_root_build_each_artifact_once(tmp_path: Path):
    """Two trains of the same variant and one of another that shares data, vq and fast, all at once."""
    other = [*SMOKE, "+ablation=wo_la"]
    procs = [_start("train", *variant, f"paths.root={tmp_path}") for variant in (MOTION_COT, MOTION_COT, other)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [err[-2000:] for _, err in outs]
    built = [run for out, _ in outs for run in _ran(out)]
    assert len(built) == len(set(built))  # no artifact built twice
    assert {s for s, _ in built} >= {"data", "vq", "lme", "pretrain", "finetune", "eval"}
    assert len({k for s, k in built if s == "finetune"}) == 2 and len({k for s, k in built if s == "vq"}) == 1
    runs = [json.loads(p.read_text()) for p in (tmp_path / "runs").glob("*/run.json")]
    assert len(runs) == len(built) and all(r["status"] == "finished" for r in runs)
    verify = run_cli("artifacts", "verify", f"paths.root={tmp_path}")
    assert verify.returncode == 0 and verify.stdout.strip().endswith(f"{len(built)} artifact(s) checked, 0 damaged, 0 stale")


def test_damaged_artifact_is_named_in_one_line_never_used_and_rebuilt_on_request(tmp_path: Path, capsys):
    root = [f"paths.root={tmp_path}", "preset=smoke", "tracker=none"]
    assert run_cli("data", "generate", *root).returncode == 0
    artifact = next((tmp_path / "artifacts" / "data").glob("*/"))
    parquet = next(artifact.glob("demos/data/**/*.parquet"))
    parquet.write_bytes(parquet.read_bytes()[: parquet.stat().st_size // 2])  # a half-copied file

    reused = run_cli("data", "generate", *root)
    lines = reused.stderr.strip().splitlines()
    assert reused.returncode == 2 and len(lines) == 1, reused.stderr
    assert str(parquet) in lines[0] and "the manifest records" in lines[0] and "stages.force=[data]" in lines[0]
    assert main(["artifacts", "verify", "data", *root]) == 1  # in-process: the fault is on disk, not in the CLI
    assert f"damaged  {parquet}" in capsys.readouterr().out

    rebuilt = run_cli("data", "generate", *root, "artifacts.on_damage=rebuild")
    assert rebuilt.returncode == 0, rebuilt.stderr[-2000:]
    assert len([line for line in rebuilt.stderr.splitlines() if line.startswith("[damaged]")]) == 1
    assert main(["artifacts", "verify", *root]) == 0

    (artifact / MANIFEST).write_text((artifact / MANIFEST).read_text()[:40])  # a manifest cut short
    garbled = run_cli("data", "generate", *root)
    assert garbled.returncode == 2 and len(garbled.stderr.strip().splitlines()) == 1
    assert f"{artifact / MANIFEST}: unreadable" in garbled.stderr


def test_wandb_failing_at_init_leaves_the_stage_finished_with_one_warning(tmp_path: Path):
    done = run_cli("data", "generate", "preset=smoke", f"paths.root={tmp_path}", "tracker=wandb_offline",
                   env={"WANDB__SERVICE_WAIT": "0.001"})  # wandb-core cannot come up in time
    assert done.returncode == 0, done.stderr[-2000:]
    warnings = [line for line in done.stderr.splitlines() if "W&B" in line]
    assert len(warnings) == 1 and warnings[0].startswith("warning: W&B failed at init")
    assert "Traceback" not in done.stderr and "Exception" not in done.stderr, done.stderr[-3000:]
    run_dir = next((tmp_path / "runs").glob("*-data-*"))
    info = json.loads((run_dir / "run.json").read_text())
    assert info["status"] == "finished" and info["wandb_error"].startswith("at init")
    assert (run_dir / "summary.json").is_file() and (run_dir / "config.yaml").is_file()
    assert next((tmp_path / "artifacts" / "data").glob(f"*/{MANIFEST}")).is_file()


def _under_size_limit(limit: int, *args: str) -> str:
    """Run ``cowvla ARGS`` with files limited to ``limit`` bytes; check it failed in one line and return that line."""
    full = subprocess.run([sys.executable, "-m", "cowvla.cli", *args], cwd=REPO, text=True, capture_output=True,
                          timeout=300, preexec_fn=_file_size_limit(limit), env={**os.environ, "OMP_NUM_THREADS": "1"})
    errors = [line for line in full.stderr.splitlines() if "error" in line.lower()]
    assert full.returncode == 1 and "Traceback" not in full.stderr and len(errors) == 1, full.stderr[-3000:]
    return errors[0]


def test_disk_full_during_a_dataset_or_checkpoint_is_one_line_and_the_rerun_finishes(tmp_path: Path):
    root = f"paths.root={tmp_path}"
    error = _under_size_limit(1_000_000, "data", "generate", "preset=smoke", "tracker=none", root)  # parquet ~3 MB
    assert error.startswith("cowvla data: error:") and "File too large" in error and "make room and rerun" in error
    assert not list((tmp_path / "artifacts" / "data").glob("*/" + MANIFEST))
    assert run_cli("data", "generate", "preset=smoke", "tracker=none", root).returncode == 0  # over the leftovers

    error = _under_size_limit(2_000_000, "train", *MOTION_COT, root)  # vq's first checkpoint is ~3 MB
    assert "writing the step-2 checkpoint failed" in error and "File too large" in error
    assert not list(tmp_path.rglob(".*.tmp-*")) and not list((tmp_path / "artifacts" / "vq").glob("*/" + MANIFEST))

    rerun = run_cli("train", *MOTION_COT, root, timeout=300)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    assert main(["artifacts", "verify", root]) == 0


def test_wandb_dying_mid_run_leaves_the_stage_finished_with_one_warning(tmp_path: Path):
    proc = _start("data", "generate", "preset=smoke", f"paths.root={tmp_path}", "tracker=wandb_offline")

    def wandb_core_killed() -> int | None:
        """SIGKILL the W&B service process once the run has started (run.json has its W&B id)."""
        started = [p for p in tmp_path.glob("runs/*/run.json") if "wandb_id" in json.loads(p.read_text())]
        pids = subprocess.run(["pgrep", "-P", str(proc.pid), "-f", "wandb-core"], capture_output=True,
                              text=True).stdout.split() if started else []
        for pid in pids:
            os.kill(int(pid), signal.SIGKILL)
        return int(pids[0]) if pids else None

    deadline = time.time() + 120
    while wandb_core_killed() is None and time.time() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.05)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr[-3000:]
    warnings = [line for line in stderr.splitlines() if line.startswith("warning: W&B")]
    assert len(warnings) == 1 and warnings[0].startswith("warning: W&B failed mid-run"), stderr[-3000:]
    assert "Traceback" not in stderr and "Exception" not in stderr, stderr[-3000:]
    run_dir = next((tmp_path / "runs").glob("*-data-*"))
    info = json.loads((run_dir / "run.json").read_text())
    assert info["status"] == "finished" and info["wandb_error"].startswith("mid-run")
    assert (run_dir / "summary.json").is_file()
    assert next((tmp_path / "artifacts" / "data").glob(f"*/{MANIFEST}")).is_file()


KILLED_STUDY = """
base: ["+ablation=wo_la"]
optuna:
  study_name: killed
  direction: maximize
  objective: success/average
  n_trials: 2
  params:
    finetune.lambda1: {type: float, low: 0.0, high: 1.0}
rows: [finetune.lambda1]
"""


def test_optuna_study_killed_mid_trial_resumes_with_that_trial_marked_failed(tmp_path: Path):
    import optuna

    (tmp_path / "defs").mkdir()
    (tmp_path / "defs" / "killed.yaml").write_text(KILLED_STUDY)
    args = ["sweep", "killed", "-m", *SMOKE, f"paths.root={tmp_path / 'root'}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "COWVLA_SWEEPS_DIR": str(tmp_path / "defs")}
    proc = subprocess.Popen([sys.executable, "-m", "cowvla.cli", *args], cwd=REPO, text=True, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _kill_when(proc, lambda: 0 if list((tmp_path / "root").glob(f"artifacts/vq/*/{MANIFEST}")) else None,
               "the first trial's vq artifact")  # the trial is still running: data and vq done, the rest not

    rerun = run_cli(*args, env={"COWVLA_SWEEPS_DIR": str(tmp_path / "defs")}, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    study = optuna.load_study(study_name="killed", storage=f"sqlite:///{tmp_path / 'root/sweeps/killed/optuna.db'}")
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.FAIL, optuna.trial.TrialState.COMPLETE]
    assert len(list((tmp_path / "root").glob(f"artifacts/vq/*/{MANIFEST}"))) == 1  # the killed trial's work was kept
