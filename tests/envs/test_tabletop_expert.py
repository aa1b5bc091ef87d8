"""The scripted expert, recorded episodes, generic video and the throughput benchmark."""

import numpy as np
import pytest

from cowvla.envs.tabletop import (
    ScriptedExpert, TabletopVecEnv, collect_episodes, eval_seeds, generic_videos, get_task, get_tasks, play_tasks,
)
from cowvla.envs.tabletop.bench import bench_env
from cowvla.envs.tabletop.collect import STOP_ACTION
from cowvla.envs.tabletop.tasks import EVAL_SEED_BASE

# One task of each kind: spatial selector, object recognition, stacking, region, two-step long.
TASKS = [get_task("spatial", 8), get_task("object", 9), get_task("goal", 7), get_task("goal", 8), get_task("long", 2)]


def _run(expert, tasks, seeds):
    env = TabletopVecEnv(tasks, 32)
    env.reset(seeds)
    labels, executed = [], []
    while not env.done.all():
        label, act = expert.act(env)
        labels.append(label)
        executed.append(act)
        env.step(act)
    return env, np.stack(labels), np.stack(executed)


def test_expert_solves_every_kind_of_task_from_eval_states():
    tasks = [t for t in TASKS for _ in range(4)]
    seeds = [s for t in TASKS for s in eval_seeds(t.suite, t.index, 4)]
    env, _, _ = _run(ScriptedExpert(0), tasks, seeds)
    assert env.success.all()


def test_perturbed_expert_recovers_and_labels_the_clean_action():
    tasks = [t for t in TASKS for _ in range(2)]
    env, labels, executed = _run(ScriptedExpert(1, noise=0.0, perturb_prob=0.5, perturb_scale=0.8), tasks, list(range(10)))
    assert env.success.all()
    differs = (np.abs(labels - executed) > 1e-6).any(-1)
    assert 0.3 < differs.mean() < 0.7  # about half the steps were perturbed
    _, clean_labels, clean_executed = _run(ScriptedExpert(1, noise=0.0), tasks, list(range(10)))
    np.testing.assert_array_equal(clean_labels, clean_executed)


def test_expert_noise_is_executed_and_labels_stay_smooth():
    """Every executed step carries the noise; the labels are the clean heading, so along one
    leg consecutive label moves barely change while executed moves jitter by ~noise."""
    tasks = [get_task("object", 0)] * 4
    env, labels, executed = _run(ScriptedExpert(2, noise=0.1), tasks, list(range(4)))
    assert env.success.all()
    assert (np.abs(labels[..., :2] - executed[..., :2]) > 1e-6).all(-1).mean() > 0.9
    first_leg = labels[:6, :, :2]  # heading for the object, far from it
    assert np.abs(np.diff(first_leg, axis=0)).max() < 0.1
    assert np.abs(np.diff(executed[:6, :, :2], axis=0)).mean() > 0.05


def test_expert_is_deterministic_and_varies_between_episodes():
    tasks = [get_task("goal", 0)] * 2
    _, a, _ = _run(ScriptedExpert(3), tasks, [5, 6])
    _, b, _ = _run(ScriptedExpert(3), tasks, [5, 6])
    np.testing.assert_array_equal(a, b)
    _, c, _ = _run(ScriptedExpert(4), tasks, [5, 6])
    assert a.shape != c.shape or not np.allclose(a, c)  # another expert seed: another path


def test_collected_episodes_are_consistent_recordings():
    tasks = [get_task("goal", 1), play_tasks()[6]]
    episodes = collect_episodes(tasks, 3, seed=11, image_size=32, perturb_prob=0.3, progress=False)
    assert [e.task_index for e in episodes] == [tasks[0].global_index] * 3 + [tasks[1].global_index] * 3
    for e in episodes:
        assert e.success and e.seed < EVAL_SEED_BASE
        assert e.frames.shape[1:] == (32, 32, 3) and e.actions.shape == (e.length, 3) and e.ee_pos.shape == (e.length, 2)
        assert np.abs(e.actions).max() <= 1 and (e.actions[-1] == STOP_ACTION).all()
        task = {t.global_index: t for t in tasks}[e.task_index]
        first = TabletopVecEnv([task], 32).reset([e.seed])
        np.testing.assert_array_equal(first.image[0], e.frames[0])
        assert (np.diff(e.frames.astype(int), axis=0) != 0).any(axis=(1, 2, 3)).all()  # every step moves something
    again = collect_episodes(tasks, 3, seed=11, image_size=32, perturb_prob=0.3, progress=False)
    assert all(np.array_equal(x.frames, y.frames) and np.array_equal(x.actions, y.actions) for x, y in zip(episodes, again))


def test_generic_videos_are_action_free_moving_shapes():
    clips = generic_videos(3, 6, 32, seed=2)
    assert len(clips) == 3
    for c in clips:
        assert c.suite == "generic" and c.actions is None and c.instruction == ""
        assert c.frames.shape == (6, 32, 32, 3)
        assert (c.frames[0] != c.frames[-1]).any()
    assert all(np.array_equal(x.frames, y.frames) for x, y in zip(clips, generic_videos(3, 6, 32, seed=2)))
    with pytest.raises(ValueError, match="image size"):
        generic_videos(1, 4, 16, seed=0)


def test_bench_env_reports_throughput():
    result = bench_env(4, image_size=32, steps=10)
    assert result["steps_per_s"] > 0 and result["env_steps"] == 40


def test_all_suites_solvable_from_their_first_eval_state():
    tasks = [t for s in ("spatial", "object", "goal", "long") for t in get_tasks(s)]
    env, _, _ = _run(ScriptedExpert(0), tasks, [eval_seeds(t.suite, t.index, 1)[0] for t in tasks])
    assert env.success.all()
