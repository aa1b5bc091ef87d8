"""The evaluator: counts and intervals on a policy of known success, videos, reference policies."""

import json

import av
import numpy as np
import pytest

from cowvla.envs.tabletop import TabletopVecEnv, collect_episodes, get_task, get_tasks
from cowvla.envs.tabletop.collect import STOP_ACTION
from cowvla.evaluation import RandomPolicy, ReplayPolicy, ScriptedPolicy, evaluate, wilson_interval


class ExpertOnSomeTasks:
    """Acts as the expert on the tasks in ``solve`` and stands still on the others.

    No predicate holds at the start and standing still changes nothing, so the others fail
    for certain; the expert solves every one of these evaluation states (checked below).
    """

    def __init__(self, solve: set[str]):
        self.solve = solve
        self._expert = ScriptedPolicy(seed=0)

    def bind(self, env):
        self._expert.bind(env)

    def reset(self, tasks):
        self._expert.reset(tasks)
        self._mask = np.array([t.name in self.solve for t in tasks])

    def act(self, obs):
        return np.where(self._mask[:, None], self._expert.act(obs), STOP_ACTION)


def test_counts_and_intervals_for_a_policy_of_known_success():
    solve = {t.name for t in get_tasks("goal")[:3]} | {get_tasks("spatial")[0].name}
    result = evaluate(ExpertOnSomeTasks(solve), suites=("goal", "spatial"), episodes_per_task=3,
                      image_size=32, batch_size=16, progress=False)
    frame = result.to_frame()
    assert len(frame) == 60 and set(frame.suite) == {"goal", "spatial"}
    tasks = result.per_task()
    assert [t["success"] for t in tasks] == [1.0] * 3 + [0.0] * 7 + [1.0] + [0.0] * 9
    assert all(t["n"] == 3 for t in tasks)
    suites = result.per_suite()
    assert (suites["goal"]["successes"], suites["goal"]["n"]) == (9, 30)
    assert (suites["spatial"]["successes"], suites["spatial"]["n"]) == (3, 30)
    assert (suites["goal"]["ci_low"], suites["goal"]["ci_high"]) == wilson_interval(9, 30)
    average = result.average()
    assert (average["successes"], average["n"], average["success"]) == (12, 60, 0.2)
    assert (average["ci_low"], average["ci_high"]) == wilson_interval(12, 60)
    summary = json.loads(json.dumps(result.summary()))
    assert summary["suites"]["spatial"]["success"] == 0.1 and len(summary["tasks"]) == 20
    table = result.format_table()
    assert "goal" in table and "0.300" in table and "average" in table


def test_videos_are_written_one_per_task_first(tmp_path):
    result = evaluate(ScriptedPolicy(0), suites="goal", episodes_per_task=2, image_size=32,
                      video_dir=tmp_path, n_videos=3, progress=False)
    videos = sorted(tmp_path.glob("*.mp4"))
    assert [v.name.split("_")[1] for v in videos] == ["00", "01", "02"]
    seed = int(videos[0].stem.split("_")[-2])
    record = next(r for r in result.records if r.task_index == 0 and r.seed == seed)
    with av.open(str(videos[0])) as container:
        n_frames = sum(1 for _ in container.decode(video=0))
    assert n_frames == record.steps + 1  # the initial frame and one per step
    assert "success" in videos[0].name


def test_random_and_replay_policies_stay_low():
    random = evaluate(RandomPolicy(0), suites="object", episodes_per_task=2, image_size=32, progress=False)
    assert random.average()["success"] <= 0.1
    tasks = get_tasks("spatial")
    demos = collect_episodes(tasks, 2, seed=5, image_size=32, progress=False)
    replay = evaluate(ReplayPolicy(demos), suites="spatial", episodes_per_task=3, image_size=32, progress=False)
    assert replay.average()["success"] <= 0.3


def test_replay_from_the_demo_state_reproduces_the_demo():
    task = get_task("long", 7)
    # Without executed-action noise the labels are exactly what was executed.
    demos = collect_episodes([task], 2, seed=9, image_size=32, progress=False, noise=0.0)
    env = TabletopVecEnv([task, task], 32)
    obs = env.reset([d.seed for d in demos])
    policy = ReplayPolicy(demos)
    policy.reset([task, task])
    frames = [obs.image]
    while not env.done.all():
        obs, success, _ = env.step(policy.act(obs))
        frames.append(obs.image)
    assert success.all()  # the world is deterministic, so open loop from the same state works
    for b, demo in enumerate(demos):
        np.testing.assert_array_equal(np.stack(frames)[: demo.length, b], demo.frames)


def test_given_initial_states_replace_the_evaluation_seeds():
    tasks = get_tasks("goal")
    demos = collect_episodes(tasks, 2, seed=9, image_size=32, progress=False, noise=0.0)
    seeds = {t.global_index: [d.seed for d in demos if d.task_index == t.global_index] for t in tasks}
    # Replaying each demo from its own initial state reproduces it, so every episode succeeds
    # (from the evaluation seeds the same replays stay low, as tested above).
    replay = evaluate(ReplayPolicy(demos), suites="goal", episodes_per_task=2, image_size=32, progress=False,
                      initial_states=seeds)
    assert replay.average()["success"] == 1.0
    assert [r.seed for r in replay.records] == [s for t in tasks for s in seeds[t.global_index]]
    with pytest.raises(ValueError, match="has 2 given initial states; expected at least 3"):
        evaluate(ReplayPolicy(demos), suites="goal", episodes_per_task=3, progress=False, initial_states=seeds)


def test_bad_evaluation_requests_raise():
    with pytest.raises(ValueError, match="kitchen"):
        evaluate(RandomPolicy(0), suites=("kitchen",), progress=False)
    with pytest.raises(ValueError, match="video_dir"):
        evaluate(RandomPolicy(0), suites="goal", n_videos=2, progress=False)
    with pytest.raises(ValueError, match="episodes"):
        evaluate(RandomPolicy(0), suites="goal", episodes_per_task=0, progress=False)
    with pytest.raises(ValueError, match="no demo"):
        ReplayPolicy([]).reset([get_task("goal", 0)])
