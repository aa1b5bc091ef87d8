"""The tabletop world behind the benchmark contract: the same tasks, states and episodes as the world itself."""

from __future__ import annotations

import numpy as np
import pytest

from cowvla.benchmarks import get_benchmark
from cowvla.benchmarks.tabletop import TabletopBenchmark
from cowvla.config.compose import compose
from cowvla.envs.tabletop import ScriptedExpert, TabletopVecEnv, eval_seeds, suite_tasks, validation_seeds
from cowvla.errors import UserError


def test_the_config_picks_the_tabletop_with_its_clutter():
    bench = get_benchmark(compose(["benchmark.clutter=0.5"]).benchmark)
    assert isinstance(bench, TabletopBenchmark) and bench.clutter == 0.5
    assert bench.action_dim == 3 and bench.views == ("image",)


def test_tasks_and_initial_states_are_the_worlds_own():
    bench = TabletopBenchmark()
    tasks = bench.tasks(["goal", "long"], {"goal": [1, 2]})
    assert tasks == suite_tasks(["goal", "long"], {"goal": [1, 2]})
    assert bench.initial_states(tasks[0], 5) == eval_seeds("goal", 1, 5)
    assert bench.initial_states(tasks[0], 5, "validation") == validation_seeds("goal", 1, 5)


def test_its_environment_steps_exactly_like_the_world_and_measures_the_grasp():
    bench = TabletopBenchmark(clutter=0.25)
    tasks = bench.tasks(["object"], {"object": [0, 1]})
    seeds = [7, 8]
    ours, plain = bench.make_env(tasks, 32), TabletopVecEnv(tasks, 32, 0.25)
    a, b = ours.reset(seeds), plain.reset(seeds)
    expert = ScriptedExpert(0, noise=0.0)
    while not ours.done.all():
        action = expert.act(ours)[1]
        a, _, _ = ours.step(action)
        b, _, _ = plain.step(action)
        np.testing.assert_array_equal(a.image, b.image)
    assert bench.frames(a).shape == (2, 1, 32, 32, 3)
    measures = ours.measures()
    assert ours.success.all() and (measures["grasped_target"] == 1.0).all() and (measures["progress"] == 1.0).all()


def test_a_dataset_source_is_refused_for_the_generated_world():
    with pytest.raises(UserError, match="data.source=/x: the tabletop world generates its data"):
        compose(["data.source=/x"])
