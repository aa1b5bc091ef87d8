"""The privileged state vector reads the true state in its documented layout, and demos record it."""

from __future__ import annotations

import numpy as np

from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.envs.tabletop import STATE_DIM, ScriptedExpert, TabletopVecEnv, collect_episodes, eval_seeds, get_task
from cowvla.envs.tabletop.world import MAX_OBJECTS


def test_layout_starts_with_the_arm_and_ends_with_the_predicates():
    task = get_task("goal", 0)  # red cube onto the plate
    env = TabletopVecEnv([task] * 2, 32)
    env.reset(eval_seeds("goal", 0, 2))
    state = env.privileged_state()
    assert state.shape == (2, STATE_DIM) and state.dtype == np.float32
    np.testing.assert_allclose(state[:, :2], env.state.ee, rtol=1e-6)
    assert (state[:, 2] == 0).all()  # gripper open
    assert (state[:, 3] == 1).all() and (state[:, 4 : 4 + MAX_OBJECTS] == 0).all()  # holding nothing
    np.testing.assert_allclose(state[:, 3 + MAX_OBJECTS + 1 : 3 + MAX_OBJECTS + 3], env.state.obj_pos[:, 0], rtol=1e-6)
    assert (state[:, -2:] == env.goal_status()).all()

    expert = ScriptedExpert(0, noise=0.0)
    while not (env.state.held >= 0).all():
        label, _ = expert.act(env)
        env.step(label)
    held = env.privileged_state()[:, 3 : 4 + MAX_OBJECTS]
    assert (held.argmax(1) == env.state.held + 1).all()


def test_demos_record_the_state_and_the_dataset_round_trips_it(tmp_path):
    episodes = collect_episodes([get_task("object", 1)], 2, seed=3, image_size=32, progress=False)
    assert all(e.env_state.shape == (e.length, STATE_DIM) for e in episodes)
    write_dataset(tmp_path / "demos", episodes, fps=10, progress=False)
    dataset = LeRobotDataset(tmp_path / "demos")
    assert dataset.features["observation.environment_state"]["shape"] == [STATE_DIM]
    for i, e in enumerate(episodes):
        np.testing.assert_array_equal(dataset.environment_state(i), e.env_state)
        np.testing.assert_array_equal(dataset.episode(i).env_state, e.env_state)
