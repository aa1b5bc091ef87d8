"""Meta-World behind the benchmark contract (slow tier, about 90 s: needs `make metaworld-deps`;
skipped without it).

Episodes are short and few: a frame costs ~10-15 ms of CPU under OSMesa, stepping ~0.5 ms.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from cowvla.benchmarks import get_benchmark
from cowvla.config.compose import compose
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.evaluation import ExpertChunkPolicy, RandomPolicy, evaluate

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(importlib.util.find_spec("metaworld") is None,
                                 reason="Meta-World is not installed (make metaworld-deps)")]


@pytest.fixture(scope="module", autouse=True)
def offscreen_gl():
    """The simulator module picks MuJoCo's OpenGL backend (MUJOCO_GL) before mujoco is first
    imported; the tests below import metaworld themselves, so it comes first."""
    import cowvla.benchmarks.metaworld_sim  # noqa: F401


@pytest.fixture(scope="module")
def mt10():
    cfg = compose(["benchmark=metaworld_mt10"])
    return cfg, get_benchmark(cfg.benchmark)


def test_the_suites_are_metaworlds_mt10_and_lerobots_difficulty_groups_of_all_fifty():
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS, MT10_V3

    mt10 = compose(["benchmark=metaworld_mt10"]).benchmark
    assert list(mt10.tasks.mt10) == list(MT10_V3)
    groups = compose(["benchmark=metaworld_mt50"]).benchmark
    assert list(groups.suites) == ["easy", "medium", "hard", "very_hard"]
    named = [name for suite in groups.suites for name in groups.tasks[suite]]
    assert sorted(named) == sorted(ALL_V3_ENVIRONMENTS) and len(named) == 50
    assert set(groups.instructions) == set(ALL_V3_ENVIRONMENTS)


def test_the_scripted_policy_solves_every_mt10_task_from_its_first_demo_state(mt10):
    cfg, bench = mt10
    tasks = bench.tasks(["mt10"])
    first_demo_state = 1000 * (cfg.benchmark.seed * 1000 + 3) * 50  # the demos split's first state (metaworld_sim)
    states = {t.global_index: [first_demo_state] for t in tasks}
    result = evaluate(bench.scripted_policy(0), ["mt10"], 1, 16, 10, initial_states=states, benchmark=bench,
                      progress=False)
    assert [r.success for r in result.records] == [True] * 10, result.format_table(tasks=True)


def test_evaluation_and_validation_states_are_fixed_and_disjoint(mt10):
    from cowvla.benchmarks.metaworld_sim import metaworld_task

    _, bench = mt10
    task = bench.tasks(["mt10"])[2]
    evaluation, validation = bench.initial_states(task, 50), bench.initial_states(task, 50, "validation")
    assert not set(evaluation) & set(validation)
    goals = {metaworld_task("pick-place-v3", s).data for s in evaluation + validation}
    assert len(goals) == 100  # 100 distinct object and goal placements
    assert metaworld_task("pick-place-v3", 7).data == metaworld_task("pick-place-v3", 7).data


def test_frames_are_upright_the_gripper_above_the_table(mt10):
    """Recolour the table green and the gripper blue in a renderer of its own, then find both:
    in an upright frame of the corner camera the gripper's pixels lie above the table's."""
    import mujoco

    from cowvla.benchmarks.metaworld_sim import MetaWorldVecEnv, RenderSettings, _renderer

    _, bench = mt10
    task = bench.tasks(["mt10"])[0]
    render = RenderSettings(96, ("corner4",), False, 1)  # a setting no other test uses: its renderer is recoloured
    model = _renderer("reach-v3", render).model
    body = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g]) for g in range(model.ngeom)}
    assert {"tablelink", "hand"} <= body
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g])
        colour = {"tablelink": [0, 1, 0, 1], "hand": [0, 0, 1, 1], "rightpad": [0, 0, 1, 1], "leftpad": [0, 0, 1, 1]}.get(name)
        if colour is not None:
            model.geom_matid[g], model.geom_rgba[g] = -1, colour
    env = MetaWorldVecEnv([task], ["reach-v3"], render)
    frame = env.reset([0]).image[0].astype(int)
    env.close()
    r, g, b = frame[..., 0], frame[..., 1], frame[..., 2]
    table_rows = np.nonzero((g > r + 30) & (g > b + 30))[0]
    gripper_rows = np.nonzero((b > r + 30) & (b > g + 30))[0]
    assert len(table_rows) > 100 and len(gripper_rows) > 5
    assert gripper_rows.mean() < table_rows.mean()


def test_frames_are_read_before_the_environments_step_on(mt10):
    _, bench = mt10
    task = bench.tasks(["mt10"])[0]
    env = bench.make_env([task], 16)
    first = env.reset([0])
    second, _, _ = env.step(bench.idle_action()[None])
    assert second.views.shape == (1, 1, 16, 16, 3) and second.state.shape == (1, 4)
    with pytest.raises(RuntimeError, match="after its environments stepped on"):
        first.image
    env.close()


def test_the_expert_chunks_lookahead_leaves_the_environment_as_it_was(mt10):
    from cowvla.benchmarks.metaworld_sim import expert_lookahead

    _, bench = mt10
    tasks = bench.tasks(["mt10"], {"mt10": [1, 3]})
    env = bench.make_env(tasks, 16)
    env.reset([4, 5])
    for _ in range(3):
        env.step(env.expert_actions())
    before = env.privileged_state()
    plan = expert_lookahead(env, 5)
    assert plan.shape == (2, 5, 4)
    np.testing.assert_array_equal(env.privileged_state(), before)
    stepped = [env.step(plan[:, k])[0] for k in range(5)][-1]  # replaying the plan goes where the lookahead went
    assert np.isfinite(stepped.state).all()
    env.close()
    result = evaluate(ExpertChunkPolicy(None, 10, lookahead=expert_lookahead), ["mt10"], 1, 16, 2,
                      task_indices={"mt10": [0, 5]}, benchmark=bench, progress=False)
    assert result.average()["success"] == 1.0


def test_random_actions_fail_and_the_episode_runs_to_metaworlds_step_limit(mt10):
    _, bench = mt10
    result = evaluate(RandomPolicy(0, 4), ["mt10"], 1, 16, 1, task_indices={"mt10": [7]}, benchmark=bench, progress=False)
    assert result.records[0].success is False and result.records[0].steps == 500


def test_filming_one_episode_of_a_batch_renders_only_that_episode(mt10, tmp_path: Path, monkeypatch):
    from cowvla.benchmarks import metaworld_sim

    _, bench = mt10
    rendered = []
    render = metaworld_sim._Sim.render
    monkeypatch.setattr(metaworld_sim._Sim, "render", lambda sim, settings: rendered.append(sim.name) or render(sim, settings))
    result = evaluate(RandomPolicy(0, 4), ["mt10"], 1, 16, 3, video_dir=tmp_path, n_videos=1,
                      task_indices={"mt10": [7, 0, 6]}, benchmark=bench, progress=False)
    filmed = [r for r in result.records if r.task_name == "peg_insert_side"]  # the first job is filmed
    assert set(rendered) == {"peg-insert-side-v3"} and len(rendered) == filmed[0].steps + 1  # its first frame, one a step
    assert len(list(tmp_path.glob("*.mp4"))) == 1


def test_a_recorded_dataset_round_trips_with_the_fields_lerobot_names(mt10, tmp_path: Path):
    from cowvla.benchmarks.metaworld_sim import RenderSettings, collect

    _, bench = mt10
    reach = bench.tasks(["mt10"], {"mt10": [0]})
    render = RenderSettings(32, ("corner4", "gripperPOV"), False, 0)
    episodes = collect(bench, reach, 1, 10_000, 0.1, render, workers=1, labelled=True, progress=False)
    (episode,) = episodes
    assert episode.success and episode.actions.shape == (episode.length, 4) and set(episode.views) == {"gripperPOV"}
    write_dataset(tmp_path / "demos", episodes, fps=80, robot_type="sawyer", state_names=["ee_x", "ee_y", "ee_z", "gripper"])
    data = LeRobotDataset(tmp_path / "demos")
    assert {"observation.image", "observation.images.gripperPOV", "observation.state", "action"} <= set(data.features)
    assert data.features["observation.state"]["names"] == ["ee_x", "ee_y", "ee_z", "gripper"]
    back = data.episode(0)
    np.testing.assert_array_equal(back.frames, episode.frames)
    np.testing.assert_array_equal(back.views["gripperPOV"], episode.views["gripperPOV"])
    np.testing.assert_array_equal(back.actions, episode.actions)
    np.testing.assert_array_equal(back.env_state, episode.env_state)
    assert back.seed == episode.seed and back.instruction == "move the gripper to the goal"


def test_recorded_episodes_do_not_depend_on_the_number_of_workers(mt10):
    from cowvla.benchmarks.metaworld_sim import RenderSettings, collect

    _, bench = mt10
    tasks = bench.tasks(["mt10"], {"mt10": [0, 6]})
    render = RenderSettings(16, ("corner4",), False, 0)
    one = collect(bench, tasks, 1, 20_000, 0.3, render, workers=1, labelled=True, progress=False)
    two = collect(bench, tasks, 1, 20_000, 0.3, render, workers=2, labelled=True, progress=False)
    assert [e.seed for e in one] == [e.seed for e in two]
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a.frames, b.frames)
        np.testing.assert_array_equal(a.actions, b.actions)


def test_the_play_tasks_are_the_fifty_outside_the_chosen_ones(mt10):
    _, bench = mt10
    chosen = bench.tasks(["mt10"])
    play = bench.play_tasks(chosen)
    assert len(play) == 40 and not {t.global_index for t in play} & {t.global_index for t in chosen}
    assert {t.suite for t in play} == {"play"}
