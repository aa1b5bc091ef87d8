"""Running sweeps for real (slow): shared pre-training, kill + rerun, tables, Optuna and its dashboard, launchers."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import optuna
import pytest

from tests.conftest import REPO, SMOKE, run_cli

pytestmark = pytest.mark.slow


def test_two_run_sweep_shares_pretraining_survives_kill_and_writes_table(tmp_path: Path):
    args = ["sweep", "lambda_grid", "-m", "--only", "0,1", *SMOKE, f"paths.root={tmp_path}"]
    proc = subprocess.Popen([sys.executable, "-m", "cowvla.cli", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    deadline = time.time() + 400
    evals = tmp_path / "artifacts" / "eval"
    while time.time() < deadline and len([p for p in evals.glob("*/manifest.json")]) < 1:
        assert proc.poll() is None, proc.communicate()[0][-3000:]
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)  # the first run is finished, the second is not
    proc.wait()
    assert len(list(evals.glob("*/manifest.json"))) == 1

    rerun = run_cli(*args, timeout=600)
    assert rerun.returncode == 0, rerun.stdout[-3000:] + rerun.stderr[-3000:]
    first_job = rerun.stdout.split("#1 :")[0]
    assert "[ran   ]" not in first_job  # the finished run is entirely reused
    assert len(list((tmp_path / "artifacts" / "pretrain").glob("*/manifest.json"))) == 1
    assert len(list(evals.glob("*/manifest.json"))) == 2
    table = (tmp_path / "sweeps" / "lambda_grid" / "lambda_grid.md").read_text()
    assert "| 0.0 | 0.0 |" in table and "| 0.1 | 0.0 |" in table and "Average" in table
    assert (tmp_path / "sweeps" / "lambda_grid" / "lambda_grid.tex").read_text().startswith("\\begin{tabular}")
    measures = (tmp_path / "sweeps" / "lambda_grid" / "lambda_grid_measures.md").read_text().splitlines()
    assert measures[0] == "| finetune.lambda1 | finetune.lambda2 | progress | grasp | final distance |" and len(measures) == 4

    subset = run_cli("sweep", "lambda_grid", "-m", "--only", "1", *SMOKE, f"paths.root={tmp_path}", timeout=600)
    assert subset.returncode == 0, subset.stdout[-3000:] + subset.stderr[-3000:]
    table = (tmp_path / "sweeps" / "lambda_grid" / "lambda_grid.md").read_text()
    assert "| 0.0 | 0.0 |" in table and "| 0.1 | 0.0 |" in table  # run 0 finished earlier: still tabulated


OPTUNA_SWEEP = """
base: ["+ablation=motion_cot"]
optuna:
  study_name: test_study
  storage: null
  direction: maximize
  objective: success/average
  n_trials: {n}
  seed: 3
  params:
    finetune.lambda1: {{type: float, low: -1.0, high: 1.0}}
rows: [finetune.lambda1]
"""


@pytest.fixture(scope="module")
def optuna_study(tmp_path_factory) -> tuple[Path, dict]:
    """A real smoke study: 3 trials, then the same study resumed to 5 (root, env of its sweep file)."""
    root = tmp_path_factory.mktemp("optuna")
    sweeps = root / "sweeps_def"
    sweeps.mkdir()
    env = {"COWVLA_SWEEPS_DIR": str(sweeps)}
    for n in (3, 5):
        (sweeps / "opt.yaml").write_text(OPTUNA_SWEEP.format(n=n))
        result = run_cli("sweep", "opt", "-m", *SMOKE, "eval.episodes_per_task=1", f"paths.root={root}",
                         env=env, timeout=900)
        assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return root, env


def test_optuna_sweeper_records_failures_and_resumes(optuna_study):
    root, _ = optuna_study
    study = optuna.load_study(study_name="test_study", storage=f"sqlite:///{root / 'sweeps' / 'opt' / 'optuna.db'}")
    states = [t.state for t in study.trials]
    assert len(states) == 5  # 3 trials, then the resumed study ran 2 more
    failed = [t for t in study.trials if t.state == optuna.trial.TrialState.FAIL]
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    assert all(t.params["finetune.lambda1"] < 0 for t in failed)  # a negative lambda is a user error
    assert all(t.params["finetune.lambda1"] >= 0 for t in done)
    assert failed and done


def _get_json(url: str, deadline: float):
    while True:
        try:
            with urllib.request.urlopen(url, timeout=5) as response:
                return json.loads(response.read())
        except OSError:
            if time.time() > deadline:
                raise
            time.sleep(0.3)


def test_optuna_dashboard_serves_the_study_and_its_trials(optuna_study):
    root, env = optuna_study
    with socket.socket() as probe:  # a port free on this machine
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "cowvla.cli", "sweep", "opt", "--dashboard", "--port", str(port),
                               f"paths.root={root}"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, env={**os.environ, "OMP_NUM_THREADS": "1", **env})
    try:
        studies = _get_json(f"http://127.0.0.1:{port}/api/studies", time.time() + 60)["study_summaries"]
        study = next(s for s in studies if s["study_name"] == "test_study")
        trials = _get_json(f"http://127.0.0.1:{port}/api/studies/{study['study_id']}", time.time() + 10)["trials"]
        assert len(trials) == 5 and {t["state"] for t in trials} == {"Complete", "Fail"}
        assert all("finetune.lambda1" in {p["name"] for p in t["params"]} for t in trials)
    finally:
        server.terminate()
        output = server.communicate(timeout=30)[0]
    assert f"http://127.0.0.1:{port}/dashboard" in output


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_launchers_run_a_sweep_job(tmp_path: Path, launcher):
    result = run_cli("sweep", "lambda_grid", "-m", "--only", "1", f"launcher={launcher}", *SMOKE,
                     "eval.episodes_per_task=1", f"paths.root={tmp_path}", timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert len(list((tmp_path / "artifacts" / "eval").glob("*/manifest.json"))) == 1


def test_real_smoke_sweep_feeds_the_sensitivity_and_table_analyses(tmp_path: Path):
    common = [*SMOKE, "eval.episodes_per_task=1", f"paths.root={tmp_path}"]
    swept = run_cli("sweep", "n_la_grid", "-m", "--only", "0,5", *common, timeout=900)  # (N, l_a) = (1, 5), (2, 10)
    assert swept.returncode == 0, swept.stdout[-3000:] + swept.stderr[-3000:]
    sens = run_cli("analyze", "sensitivity", *common, timeout=300)
    assert sens.returncode == 0, sens.stderr[-3000:]
    png = tmp_path / "analysis" / "sensitivity" / "sensitivity.png"
    assert png.stat().st_size > 1000
    rows = (tmp_path / "analysis" / "sensitivity" / "sensitivity.csv").read_text().splitlines()
    assert len(rows) > 2
    tables = run_cli("analyze", "tables", "analysis.sweep=n_la_grid", *common, timeout=300)
    assert tables.returncode == 0, tables.stderr[-3000:]
    md = (tmp_path / "analysis" / "tables" / "n_la_grid.md").read_text()
    assert "| 1 | 5 |" in md and "| 2 | 10 |" in md
    measures = (tmp_path / "analysis" / "tables" / "n_la_grid_measures.md").read_text()
    assert "| 1 | 5 |" in measures and "| progress |" in measures
