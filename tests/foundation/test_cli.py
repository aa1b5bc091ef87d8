"""The real ``cowvla`` entry point: help, and bad input ending in one line with exit code 2."""

from __future__ import annotations

import pytest

from cowvla.cli import COMMANDS, main
from cowvla.paths import ablation_names
from tests.conftest import run_cli


def test_top_help_lists_every_subcommand():
    result = run_cli("--help")
    assert result.returncode == 0
    for name in ("train", "sweep", "eval", "analyze", "data", "bench", "runs"):
        assert f"  {name} " in result.stdout


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_subcommand_prints_its_own_usage(name, capsys):
    assert main([name, "--help"]) == 0
    assert capsys.readouterr().out.startswith(f"usage: cowvla {name}")


def test_train_help_lists_the_ablations_on_disk():
    result = run_cli("train", "--help")
    assert result.returncode == 0
    for name in ablation_names():
        assert name in result.stdout


@pytest.mark.parametrize(
    "args, expected",
    [
        (["train", "+ablation=nope"], "unknown ablation 'nope'"),
        (["train", "finetune.lamda1=0.1"], "finetune.lamda1"),
        (["train", "finetune.lambda2=-1"], "finetune.lambda2=-1.0: must be >= 0"),
        (["train", "finetune.n_keyframes=0"], "N must be >= 1"),
        (["train", "benchmark.image_size=40"], "benchmark.image_size=40"),
        (["eval", "policy=oracle"], "eval.policy=oracle: expected one of"),
        (["bench", "gpu"], "bench: expected one of"),
        (["frobnicate"], "unknown subcommand 'frobnicate'"),
        (["runs", "--format", "xml"], "--format xml"),
        (["data", "info", "no_such_dataset"], "dataset directory does not exist"),
        (["eval", "checkpoint=no_such_dir"], "eval.checkpoint=no_such_dir: not an artifact"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_leaves_nothing(tmp_path, args, expected):
    result = run_cli(*args, f"paths.root={tmp_path}", cwd=tmp_path)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []  # no artifact or run directory half-written
