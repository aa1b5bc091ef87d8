"""The batched environment: determinism, rendering ground truth, dynamics, predicates, limits."""

import numpy as np
import pytest

from cowvla.envs.tabletop import ACTION_DIM, TabletopVecEnv, eval_seeds, get_task, get_tasks
from cowvla.envs.tabletop.world import MAX_STEP, goal_centers

STAY_OPEN = np.array([0.0, 0.0, -1.0])


def _rollout(env, seeds, actions):
    obs = [env.reset(seeds)]
    for a in actions:
        obs.append(env.step(a)[0])
    return obs


def test_same_seed_same_episode_and_other_seeds_differ():
    tasks = [get_task("spatial", 0), get_task("object", 3), get_task("long", 5)]
    actions = np.random.default_rng(0).uniform(-1, 1, (12, 3, ACTION_DIM))
    a = _rollout(TabletopVecEnv(tasks, 32), [1, 2, 3], actions)
    b = _rollout(TabletopVecEnv(tasks, 32), [1, 2, 3], actions)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.image, y.image)
        np.testing.assert_array_equal(x.ee_pos, y.ee_pos)
        np.testing.assert_array_equal(x.arm_mask, y.arm_mask)
    other = TabletopVecEnv(tasks, 32).reset([4, 5, 6])
    assert all((other.image[i] != a[0].image[i]).any() for i in range(3))


def test_initial_object_positions_vary_with_the_seed():
    env = TabletopVecEnv([get_task("goal", 0)] * 10, 32)
    env.reset(eval_seeds("goal", 0, 10))
    red_cube = env.state.obj_pos[:, 0]
    assert np.ptp(red_cube, axis=0).min() > 0.3  # spread over the table, not jittered


@pytest.mark.parametrize("size", [32, 64, 224])
def test_observation_shapes_and_ground_truth(size):
    env = TabletopVecEnv([get_task("goal", 6)] * 2, size)
    obs = env.reset([0, 1])
    assert obs.image.shape == (2, size, size, 3) and obs.image.dtype == np.uint8
    assert obs.arm_mask.shape == (2, size, size) and obs.arm_mask.dtype == bool
    assert obs.ee_pos.dtype == np.float32 and (obs.step == 0).all()
    r = int(0.1 * size)  # the fingers straddle the end effector, 0.07 table units to each side
    for b in range(2):
        x, y = np.round(obs.ee_pos[b]).astype(int)
        assert obs.arm_mask[b, y - r : y + r + 1, x - r : x + r + 1].mean() > 0.1
        assert not obs.arm_mask[b, : size // 4].any()  # the arm starts at the front of the table
    moved, _, _ = env.step(np.tile([1.0, -1.0, -1.0], (2, 1)))
    np.testing.assert_allclose(moved.ee_pos - obs.ee_pos, np.tile([MAX_STEP * size, -MAX_STEP * size], (2, 1)), atol=1e-3)


def test_an_arm_move_changes_only_arm_pixels():
    env = TabletopVecEnv([get_task("object", 0)] * 4, 64)
    before = env.reset(range(4))
    after, _, _ = env.step(np.tile([-0.5, -1.0, -1.0], (4, 1)))
    changed = (before.image != after.image).any(-1)
    assert changed.sum() > 100
    assert not (changed & ~(before.arm_mask | after.arm_mask)).any()


def _to(env, b, point):
    """Teleport environment ``b``'s gripper to ``point`` (test set-up, not dynamics)."""
    env.state.ee[b] = point


def test_grasp_carry_release_and_place_success():
    env = TabletopVecEnv([get_task("goal", 0)], 32)  # red cube (slot 0) on the plate (receptacle 0)
    env.reset([7])
    cube, plate = env.state.obj_pos[0, 0].copy(), env.state.rec_pos[0, 0].copy()
    _to(env, 0, cube + 0.05)  # within the grasp radius, not on top
    _, success, done = env.step(np.array([[0.0, 0.0, 1.0]]))
    assert env.state.held[0] == 0 and not success[0]
    _, _, _ = env.step(np.array([[1.0, 0.0, 1.0]]))
    np.testing.assert_allclose(env.state.obj_pos[0, 0], env.state.ee[0])
    _to(env, 0, plate)
    env.step(np.array([[0.0, 0.0, 1.0]]))  # still held over the plate: not yet placed
    assert not env.success[0]
    obs, success, done = env.step(np.array([[0.0, 0.0, -1.0]]))
    assert env.state.held[0] == -1 and success[0] and done[0]
    np.testing.assert_allclose(env.state.obj_pos[0, 0], plate)
    frozen, _, _ = env.step(np.array([[1.0, 1.0, 1.0]]))  # done envs ignore actions
    np.testing.assert_array_equal(frozen.image, obs.image)
    assert frozen.step[0] == obs.step[0]


def test_press_button_succeeds_only_when_closed_on_it():
    env = TabletopVecEnv([get_task("goal", 6)] * 2, 32)
    env.reset([3, 3])
    for b in range(2):
        _to(env, b, env.state.button_pos[b])
    _, success, _ = env.step(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    assert success.tolist() == [True, False]


def test_step_limit_ends_an_episode_without_success():
    task = get_task("spatial", 2)
    env = TabletopVecEnv([task, get_task("long", 0)], 32)
    env.reset([0, 0])
    for t in range(task.max_steps):
        obs, success, done = env.step(np.tile(STAY_OPEN, (2, 1)))
        assert done.tolist() == [t == task.max_steps - 1, False]
    assert not success.any() and obs.step.tolist() == [task.max_steps, task.max_steps]


@pytest.mark.parametrize("size", [31, 225, 64.0])
def test_unsupported_image_size_is_rejected(size):
    with pytest.raises(ValueError, match="image size"):
        TabletopVecEnv([get_task("goal", 0)], size)


def test_bad_seeds_and_actions_are_rejected():
    env = TabletopVecEnv([get_task("goal", 0)] * 2, 32)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, ACTION_DIM)))
    with pytest.raises(ValueError, match="seeds"):
        env.reset([1])
    with pytest.raises(ValueError, match="seeds"):
        env.reset([1, -1])
    env.reset([1, 2])
    with pytest.raises(ValueError, match=r"actions have shape \(2, 2\)"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.full((2, ACTION_DIM), np.nan))


def test_goal_centre_is_the_base_object_when_stacking_and_the_region_centre_otherwise():
    tasks = get_tasks("goal")
    stack = next(t for t in tasks if "on top of" in t.instruction)
    bowl = next(t for t in tasks if "in the bowl" in t.instruction)
    env = TabletopVecEnv([stack, bowl], 64)
    env.reset([0, 0])
    target = goal_centers(env.state, env.goals)[:, 0]
    base = env.goals.ref[0, 0]
    assert base >= 0 and env.goals.ref[1, 0] < 0
    np.testing.assert_allclose(target[0], env.state.obj_pos[0, base])
    np.testing.assert_allclose(target[1], env.goals.center[1, 0])
