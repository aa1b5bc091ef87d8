"""LIBERO's real simulator behind the benchmark contract (slow tier; needs `pip install -e .[libero]`).

Few steps of few episodes: building a scene costs ~10 s and a step ~0.4 s on one CPU core
(OSMesa rendering of both cameras at 128 px).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from cowvla.benchmarks.libero import LiberoBenchmark
from cowvla.benchmarks.libero_format import upright
from cowvla.evaluation import RandomPolicy, evaluate
from tests.conftest import SMOKE

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(importlib.util.find_spec("libero") is None,
                                 reason="the LIBERO simulator is not installed (pip install -e .[libero]; make libero-deps)")]
SHORT = {"spatial": 6, "object": 6, "goal": 6, "long": 6}


@pytest.fixture(scope="module")
def bench() -> LiberoBenchmark:
    return LiberoBenchmark(max_steps=SHORT, settle_steps=2)


def _warmth(frames: np.ndarray) -> float:
    """Mean red minus blue: LIBERO's wooden table is warm, the floor and robot behind it are grey."""
    return float(frames[..., 0].astype(float).mean() - frames[..., 2].astype(float).mean())


def test_frames_come_out_upright_and_the_gripper_sign_is_the_recorded_one(bench):
    task = bench.tasks(["spatial"])[0]
    env = bench.make_env([task], 128)
    obs = env.reset(bench.initial_states(task, 1))
    raw = env.raw_frames("agentview")
    np.testing.assert_array_equal(obs.image, upright(raw))
    # The known state (spatial task 0, initial state 0): upright, the table fills the bottom rows and
    # the grey floor behind the robot the top ones; robosuite's own render has them the other way round.
    assert _warmth(obs.image[:, -24:]) > _warmth(obs.image[:, :24]) + 10
    assert _warmth(raw[:, :24]) > _warmth(raw[:, -24:]) + 10
    assert bench.frames(obs).shape == (1, 2, 128, 128, 3)
    width = lambda o: float(o.state[0, 3] - o.state[0, 4])  # the two finger positions
    opened = width(obs)
    for _ in range(4):  # +1 closes in LIBERO's demos (the importer keeps the sign as recorded)
        obs, _, _ = env.step(np.array([[0, 0, 0, 0, 0, 0, 1.0]]))
    assert width(obs) < opened - 0.005
    env.close()


def test_libero_scenes_cast_no_shadows_so_the_shadow_map_changes_nothing(bench):
    # Why LIBERO has no shadows switch (Meta-World has one): its scenes' lights all set
    # castshadow="false", so MuJoCo draws no shadow map whatever its size (bench env: the step
    # costs the same and the frames differ no more than two runs with the same setting do).
    cost = bench.shadow_cost("spatial")
    assert cost["shadowsize"] > 0 and cost["lights_casting_shadows"] == 0


def test_the_evaluator_runs_episodes_in_the_simulator(bench, tmp_path: Path):
    result = evaluate(RandomPolicy(0, action_dim=7), ["spatial"], episodes_per_task=2, image_size=64, batch_size=2,
                      video_dir=tmp_path, n_videos=1, progress=False, task_indices={"spatial": [0]}, benchmark=bench)
    frame = result.to_frame()
    assert frame.seed.tolist() == [0, 1] and (frame.steps == SHORT["spatial"]).all()  # random: no success in 6 steps
    assert not frame.success.any() and frame.grasped_target.isna().all()
    assert len(list(tmp_path.glob("spatial_00_*_0_fail.mp4"))) == 1
    assert json.dumps(result.summary())  # JSON-able, as the eval stage writes it


def test_cowvla_eval_runs_a_trained_checkpoint_in_the_simulator(tmp_path: Path, capsys):
    from cowvla.cli import main
    from cowvla.config.compose import compose
    from cowvla.stages.pipeline import run_pipeline
    from tests.benchmarks.libero_files import write_libero_file

    write_libero_file(tmp_path / "in", "pick up the black bowl and place it on the plate", demos=(0, 1), steps=40)
    assert main(["data", "import", "libero", str(tmp_path / "in"), "--out", str(tmp_path / "ds")]) == 0
    common = [*SMOKE, "benchmark=libero_spatial", f"paths.root={tmp_path / 'out'}"]
    cfg = compose([*common, f"data.source={tmp_path / 'ds'}", "+ablation=motion_cot", "finetune.curve_every=0"])
    checkpoint = run_pipeline(cfg, target="finetune")["finetune"].artifact.path
    assert main(["eval", *common, f"checkpoint={checkpoint}", "eval.suites=[spatial]", "eval.episodes_per_task=1", "eval.n_videos=1",
                 "benchmark.task_indices={spatial: [0]}", "benchmark.max_steps.spatial=12"]) == 0
    summary = json.loads(next((tmp_path / "out" / "artifacts" / "eval").glob("*/summary.json")).read_text())
    assert summary["average"]["n"] == 1 and summary["tasks"][0]["name"].startswith("pick_up_the_black_bowl")
    assert summary["decoding"]["chunks"] >= 2  # 12 steps in chunks of l_a = 10
    assert len(list((tmp_path / "out" / "artifacts" / "eval").glob("*/videos/*.mp4"))) == 1
