"""The real ``cowvla`` entry point: help, and bad input ending in one line with exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cowvla.cli import COMMANDS, main
from cowvla.paths import ablation_names
from tests.conftest import REPO, run_cli
from tests.commands.test_bad_input import CATALOGUE


def test_top_help_lists_every_subcommand():
    result = run_cli("--help")
    assert result.returncode == 0
    for name in COMMANDS:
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


def test_train_help_answers_without_loading_torch():
    # A fresh interpreter: this one has torch loaded already. The help is all a user waits for.
    code = "import sys; from cowvla.cli import main; main(['train', '--help']); print('torch' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.stdout.startswith("usage: cowvla train") and result.stdout.split()[-1] == "False"


# A few rows of the bad-input catalogue (tests/commands/test_bad_input.py runs all of them
# in-process) through the real entry point in a subprocess.
THROUGH_ENTRY_POINT = ("unknown-subcommand", "misspelt-key", "unknown-ablation", "sweep-unknown", "unknown-policy",
                       "negative-batch-size", "root-cannot-be-made")


@pytest.mark.parametrize("case", [row for row in CATALOGUE if row[0] in THROUGH_ENTRY_POINT], ids=lambda row: row[0])
def test_bad_input_exits_2_with_one_line_and_leaves_nothing(tmp_path, case):
    _, args, expected, _ = case
    own_root = any(a.startswith("paths.root=") for a in args)
    result = run_cli(*args, *([] if own_root else [f"paths.root={tmp_path}"]), cwd=tmp_path)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert list(tmp_path.iterdir()) == []  # no artifact or run directory half-written
