"""Meta-World's config, without the simulator: the instructions the docs list, and the line a user
gets when the package is missing (fast tier; the simulator's tests are in the slow tier)."""

from __future__ import annotations

import sys

from omegaconf import OmegaConf

from cowvla.cli import main
from tests.conftest import REPO


def test_docs_list_every_task_with_its_configured_instruction_and_group():
    bench = OmegaConf.load(REPO / "conf" / "benchmark" / "metaworld_mt50.yaml").benchmark
    group = {task: name.replace("_", " ") for name, tasks in bench.tasks.items() for task in tasks}
    page = (REPO / "docs" / "metaworld.md").read_text()
    rows = {cells[1].strip("` "): (cells[2].strip(), cells[4].strip())
            for line in page.splitlines() if line.startswith("| `") and (cells := line.split("|")) and len(cells) == 6}
    assert rows == {task: (group[task], sentence) for task, sentence in bench.instructions.items()}
    assert len(rows) == 50


def test_without_metaworld_installed_a_command_names_the_make_target(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "metaworld", None)  # find_spec("metaworld") is None: not installed
    code = main(["eval", "benchmark=metaworld_mt10", f"paths.root={tmp_path}"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert "benchmark=metaworld_mt10: the Meta-World simulator (import name 'metaworld') is not installed" in lines[0]
    assert "make metaworld-deps" in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_difficulty_group_names_the_groups(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("cowvla.benchmarks.metaworld.missing_simulator", lambda: None)  # only the config is read
    code = main(["eval", "benchmark=metaworld_mt50", "eval.suites=[impossible]", f"paths.root={tmp_path}"])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1
    assert "eval.suites: unknown suite 'impossible'; expected some of ['easy', 'medium', 'hard', 'very_hard']" in lines[0]
    assert list(tmp_path.iterdir()) == []
