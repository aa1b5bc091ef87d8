"""Sweep definitions: every file composes, and ``--plan`` shows runs and shared artifacts."""

from __future__ import annotations

import re

import numpy as np
import pytest

from cowvla.config.compose import compose
from cowvla.config.sweeps import load_sweep, run_configs, sweep_points
from cowvla.paths import sweep_names
from cowvla.stages.pipeline import plan_keys
from tests.conftest import run_cli

TABLE4 = {(0.0, 0.0), (0.1, 0.0), (1.0, 0.0), (0.1, 0.05), (0.1, 0.01), (1.0, 0.01)}


@pytest.mark.parametrize("name", [n for n in sweep_names() if "optuna" not in load_sweep(n)])
def test_every_run_of_every_sweep_composes(name):
    spec = load_sweep(name)
    runs = run_configs(name, spec, ["preset=smoke"])
    assert len(runs) == len(sweep_points(spec)) > 0
    assert all(cfg.experiment == name for _, cfg in runs)


def test_lambda_grid_is_the_six_pairs_of_table_4_over_one_pretraining():
    runs = run_configs("lambda_grid", load_sweep("lambda_grid"), [])
    pairs = {(cfg.finetune.lambda1, cfg.finetune.lambda2) for _, cfg in runs}
    assert pairs == TABLE4 and len(runs) == 6
    keys = [plan_keys(cfg) for _, cfg in runs]
    assert len({k["pretrain"] for k in keys}) == 1
    assert len({k["finetune"] for k in keys}) == 6


def test_n_la_grid_is_the_full_product():
    runs = run_configs("n_la_grid", load_sweep("n_la_grid"), [])
    grid = {(cfg.finetune.n_keyframes, cfg.finetune.chunk_len) for _, cfg in runs}
    assert grid == {(n, l) for n in (1, 2, 3, 4, 5) for l in (5, 10, 20, 25)}


def test_data_efficiency_shares_everything_upstream_of_finetuning():
    runs = run_configs("data_efficiency", load_sweep("data_efficiency"), [])
    grid = {(cfg.ablation, cfg.finetune.demos_per_task) for _, cfg in runs}
    assert grid == {(a, k) for a in ("wo_la", "motion_cot") for k in (5, 10, 25, 100)}
    keys = [plan_keys(cfg) for _, cfg in runs]
    for stage in ("data", "vq", "fast"):
        assert len({k[stage] for k in keys}) == 1
    assert len({k["pretrain"] for k in keys if "pretrain" in k}) == 1
    assert len({k["finetune"] for k in keys}) == 8


def test_data_efficiency_largest_point_is_the_unrestricted_run():
    """Every demo the benchmark has is all of them: the sweep's 100-demo runs reuse the
    fine-tuning, latents and evaluation of ``cowvla train`` instead of training them again."""
    runs = {(cfg.ablation, cfg.finetune.demos_per_task): cfg
            for _, cfg in run_configs("data_efficiency", load_sweep("data_efficiency"), [])}
    for ablation in ("wo_la", "motion_cot"):
        unrestricted = plan_keys(compose([f"+ablation={ablation}", "benchmark.demos_per_task=100"]))
        largest = plan_keys(runs[ablation, 100])
        for stage in ("finetune", "latents/finetune", "eval"):
            assert largest.get(stage) == unrestricted.get(stage), stage
        assert plan_keys(runs[ablation, 25])["finetune"] != unrestricted["finetune"]


def test_first_demos_per_task_keeps_dataset_order_within_each_task():
    from cowvla.stages.finetune import first_demos_per_task

    tasks = np.array([0, 0, 0, 1, 1, 2, 0])
    assert first_demos_per_task(tasks, 2).tolist() == [0, 1, 3, 4, 5]
    assert first_demos_per_task(tasks, 10).tolist() == list(range(7))


def test_plan_cli_lists_pairs_and_one_shared_pretraining(tmp_path):
    result = run_cli("sweep", "lambda_grid", "--plan", f"paths.root={tmp_path}")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert out.count("  run ") == 6
    for l1, l2 in TABLE4:
        assert f"finetune.lambda1={l1} finetune.lambda2={l2}" in out
    pretrain_line = next(line for line in out.splitlines() if line.strip().startswith("pretrain"))
    assert "1 artifact(s)" in pretrain_line and "x6" in pretrain_line
    lines = {line.split()[0]: line for line in out.splitlines() if line.startswith("  latents/")}
    assert "1 artifact(s)" in lines["latents/pretrain"] and "x6" in lines["latents/pretrain"]
    assert "x5" in lines["latents/finetune"]  # the (0, 0), (0.1, 0), (1, 0) ... rows with lambda1 > 0 share one cache
    assert not (tmp_path / "artifacts").exists()  # planning builds nothing


def test_unknown_sweep_exits_2(tmp_path):
    result = run_cli("sweep", "nope", "-m", f"paths.root={tmp_path}")
    assert result.returncode == 2 and "unknown sweep 'nope': expected one of" in result.stderr


@pytest.mark.parametrize("args, expected", [
    (["lambda_grid", "--dashboard"], "--dashboard serves an Optuna study; lambda_grid has fixed runs"),
    (["lambda_optuna", "--dashboard"], "no study storage at {root}/sweeps/lambda_optuna/optuna.db; run `cowvla sweep lambda_optuna -m` first"),
    (["lambda_optuna", "--port", "8080"], "--port goes with --dashboard"),
    (["lambda_optuna", "--dashboard", "--port", "http"], "--port 'http'; expected a TCP port number"),
])
def test_dashboard_bad_input_is_one_user_error(tmp_path, args, expected):
    from cowvla.commands.sweep import run as sweep_command
    from cowvla.errors import UserError

    with pytest.raises(UserError, match=re.escape(expected.format(root=tmp_path))):
        sweep_command([*args, f"paths.root={tmp_path}"])
    assert list(tmp_path.iterdir()) == []


def test_seed_spread_reruns_every_trained_stage_on_the_same_data():
    runs = run_configs("seed_spread", load_sweep("seed_spread"), [])
    assert {(cfg.ablation, cfg.seed) for _, cfg in runs} == {(a, s) for a in ("wo_la", "motion_cot") for s in (0, 1, 2)}
    motion = [plan_keys(cfg) for _, cfg in runs if cfg.ablation == "motion_cot"]
    assert len({k["data"] for k in motion}) == 1  # the same demos and video for every seed
    for stage in ("vq", "lme", "pretrain", "finetune", "eval"):
        assert len({k[stage] for k in motion}) == 3, stage
    # seed 0 is the main job itself: the sweep reuses `cowvla train +ablation=motion_cot`
    assert plan_keys(compose(["+ablation=motion_cot"]))["eval"] in {k["eval"] for k in motion}
