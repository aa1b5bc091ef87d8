"""The whole chain on Meta-World, two MT10 tasks, the smoke preset: data recorded from the scripted
policies, every training stage, then the closed-loop table beside the baselines (slow tier;
needs `make metaworld-deps`).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from cowvla.data.lerobot import LeRobotDataset
from tests.conftest import SMOKE, run_cli

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(importlib.util.find_spec("metaworld") is None,
                                 reason="Meta-World is not installed (make metaworld-deps)")]
TWO_TASKS = ["benchmark=metaworld_mt10", "benchmark.task_indices.mt10=[0,6]",
             "benchmark.image_size=32", "benchmark.video_episodes_per_task=1", "benchmark.play_episodes_per_task=0",
             "benchmark.demos_per_task=2", "eval.episodes_per_task=1", "reference.rows=[state_bc]"]


def test_the_smoke_chain_trains_and_evaluates_on_two_metaworld_tasks(tmp_path: Path):
    run = run_cli("train", *SMOKE, "+ablation=motion_cot", *TWO_TASKS,
                  f"paths.root={tmp_path}", timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    summary = json.loads(next((tmp_path / "summaries").rglob("motion_cot.json")).read_text())
    rows = summary["policies"]
    assert {"scripted", "expert_chunks", "random", "state_bc"} <= set(rows)
    assert rows["scripted"]["summary"]["average"]["success"] == 1.0
    assert rows["random"]["summary"]["average"]["n"] == 2
    demos = LeRobotDataset(next(tmp_path.rglob("demos/meta/info.json")).parent.parent)
    assert demos.num_episodes == 4 and demos.info["robot_type"] == "sawyer"
    assert sorted(set(demos.instructions)) == ["move the gripper to the goal", "press the button down from above"]
