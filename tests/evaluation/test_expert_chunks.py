"""ExpertChunkPolicy: the expert's chunks, planned on a copy of the world, run open loop."""

import numpy as np
import pytest

from cowvla.envs.tabletop import ScriptedExpert, TabletopVecEnv, collect_episodes, get_task, get_tasks
from cowvla.evaluation import ExpertChunkPolicy, evaluate
from cowvla.tokenizers.fast import FastTokenizer

L_A = 10


def _bound(policy, tasks, seeds):
    env = TabletopVecEnv(tasks, 32)
    obs = env.reset(seeds)
    policy.bind(env)
    policy.reset(tasks)
    return env, obs


def test_a_chunk_is_the_noise_free_expert_plan_and_runs_open_loop():
    tasks = [get_task("goal", 1), get_task("long", 3)]
    policy = ExpertChunkPolicy(None, chunk_len=L_A)
    env, obs = _bound(policy, tasks, [5, 6])
    # The plan: the noise-free expert driving its own copy of the same initial states.
    reference = TabletopVecEnv(tasks, 32)
    reference.reset([5, 6])
    expert, planned = ScriptedExpert(0, noise=0.0), []
    for _ in range(L_A):
        label, _ = expert.act(reference)
        reference.step(label)
        planned.append(label)
    # Pushing the real arm elsewhere mid-chunk does not change the chunk: it is open loop.
    rng = np.random.default_rng(0)
    executed = []
    for _ in range(L_A):
        executed.append(policy.act(obs))
        obs, _, _ = env.step(rng.uniform(-1, 1, (2, 3)).astype(np.float32))
    np.testing.assert_allclose(np.stack(executed), np.stack(planned), atol=1e-6)
    # The planning copy never stepped the real environment.
    assert (obs.step == L_A).all()


def test_fast_round_trip_keeps_the_expert_near_its_own_success():
    train = get_tasks("goal")[:4] + get_tasks("spatial")[:4]
    demos = collect_episodes(train, 4, seed=3, image_size=32, perturb_prob=0.3, progress=False)
    chunks = np.stack([e.actions[t : t + L_A] for e in demos for t in range(0, e.length - L_A + 1, 2)])
    fast = FastTokenizer.fit(chunks, vocab_size=256, scale=10.0)
    result = evaluate(ExpertChunkPolicy(fast, chunk_len=L_A), suites=("goal", "spatial"), episodes_per_task=2,
                      image_size=32, progress=False)
    assert result.average()["success"] >= 0.9


def test_bad_expert_chunk_setups_raise():
    with pytest.raises(ValueError, match="chunk_len"):
        ExpertChunkPolicy(None, chunk_len=0)
    chunks = np.random.default_rng(0).uniform(-1, 1, (64, 5, 3))
    with pytest.raises(ValueError, match="5 steps"):
        ExpertChunkPolicy(FastTokenizer.fit(chunks, vocab_size=300), chunk_len=L_A)
    with pytest.raises(RuntimeError, match="bind"):
        ExpertChunkPolicy(None).reset([get_task("goal", 0)])
