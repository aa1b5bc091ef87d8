"""Progress measures on episodes whose answers are known: a still arm, the expert, the expert
stopped after its first sub-goal, and a task with nothing to place."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cowvla.envs.tabletop import TabletopVecEnv, eval_seeds, get_task
from cowvla.evaluation import ScriptedPolicy, evaluate
from cowvla.evaluation.policies import ReadsEnvironment
from cowvla.evaluation.stats import mean_interval

STILL = np.array([0.0, 0.0, -1.0], dtype=np.float32)


class StillPolicy:
    def reset(self, tasks):
        self.n = len(tasks)

    def act(self, obs):
        return np.tile(STILL, (self.n, 1))


class FirstSubgoalOnly(ReadsEnvironment):
    """The expert until the first predicate holds, then a still arm with the gripper open."""

    def __init__(self):
        self.expert = ScriptedPolicy(seed=0, noise=0.0)

    def bind(self, env):
        super().bind(env)
        self.expert.bind(env)

    def reset(self, tasks):
        super().reset(tasks)
        self.expert.reset(tasks)
        self.stopped = np.zeros(len(tasks), dtype=bool)

    def act(self, obs):
        self.stopped |= self._env.goal_status()[:, 0]
        return np.where(self.stopped[:, None], STILL, self.expert.act(obs))


def _one_task(policy, suite: str, index: int, n: int = 3):
    return evaluate(policy, [suite], n, image_size=32, progress=False, task_indices={suite: [index]})


def test_a_still_arm_makes_no_progress_and_leaves_the_object_where_it_started():
    task = get_task("goal", 0)  # the red cube onto the plate
    result = _one_task(StillPolicy(), "goal", 0)
    env = TabletopVecEnv([task] * 3, 32)
    env.reset(eval_seeds("goal", 0, 3))
    start = np.linalg.norm(env.state.obj_pos[np.arange(3), env.goals.obj[:, 0]] - env.goals.center[:, 0], axis=1)
    frame = result.to_frame()
    assert (frame.progress == 0).all() and (frame.grasped_target == 0).all() and not frame.success.any()
    np.testing.assert_allclose(frame.final_distance, start, rtol=1e-6)
    average = result.average()
    assert average["grasp"]["success"] == 0 and average["progress"]["mean"] == 0
    assert average["final_distance"]["mean"] == pytest.approx(start.mean())


def test_the_expert_grasps_the_target_and_completes_every_predicate():
    result = _one_task(ScriptedPolicy(seed=0, noise=0.0), "goal", 0)
    frame = result.to_frame()
    assert frame.success.all() and (frame.progress == 1).all() and (frame.grasped_target == 1).all()
    assert (frame.final_distance < 0.105).all()  # inside the plate's success radius


def test_stopping_after_the_first_of_two_subgoals_is_half_the_progress():
    result = _one_task(FirstSubgoalOnly(), "long", 0)  # red cube on the plate, then blue ball in the bowl
    frame = result.to_frame()
    assert not frame.success.any() and (frame.progress == 0.5).all() and (frame.grasped_target == 1).all()
    assert result.average()["progress"] == {"mean": 0.5, "ci_low": 0.5, "ci_high": 0.5, "n": 3}


def test_a_task_with_nothing_to_place_has_no_grasp_or_distance():
    result = _one_task(ScriptedPolicy(seed=0, noise=0.0), "goal", 6)  # press the button
    frame = result.to_frame()
    assert frame.grasped_target.isna().all() and frame.final_distance.isna().all()
    summary = result.summary()["average"]
    assert "grasp" not in summary and "final_distance" not in summary and summary["progress"]["mean"] == 1.0
    assert "progress" in result.format_table()


def test_mean_interval_leaves_out_undefined_values_and_widens_with_spread():
    mean, low, high, n = mean_interval([0.0, 1.0, math.nan, 0.5])
    assert n == 3 and mean == pytest.approx(0.5) and low < 0.5 < high
    assert mean_interval([0.2]) == (0.2, 0.2, 0.2, 1)
    assert math.isnan(mean_interval([math.nan])[0]) and mean_interval([])[3] == 0
