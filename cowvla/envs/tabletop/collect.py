"""Recording scripted-expert rollouts as `Episode`s (the demos and the action-free videos).

Only successful rollouts are kept, as in LIBERO's demos; a failed one is redrawn from a fresh
seed. ``frames[t]`` is the observation before ``actions[t]``; the last frame shows the
finished task and is labelled with a stop action (no motion, gripper open), so every episode
ends on its goal image.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from tqdm import tqdm

from cowvla.data.episode import Episode
from cowvla.envs.tabletop.env import TabletopVecEnv
from cowvla.envs.tabletop.expert import ScriptedExpert
from cowvla.envs.tabletop.tasks import EVAL_SEED_BASE, TaskSpec

STOP_ACTION = np.array([0.0, 0.0, -1.0], dtype=np.float32)
# Give up when the expert fails this many times per requested episode (it never should).
_MAX_ATTEMPTS_PER_EPISODE = 5


def collect_episodes(
    tasks: Sequence[TaskSpec],
    episodes_per_task: int,
    seed: int,
    image_size: int = 64,
    perturb_prob: float = 0.0,
    progress: bool = True,
    batch_size: int = 32,
    noise: float = 0.1,
    clutter: float = 1.0,
) -> list[Episode]:
    """Successful expert rollouts, ``episodes_per_task`` per task, ordered by task then episode.

    Parameters:
        tasks: tasks to record (any suite, play included).
        episodes_per_task: episodes per task.
        seed: draws the initial-state seeds (all below the evaluation seeds) and the expert's variety.
        image_size: render size.
        perturb_prob: DART perturbation probability; labels stay the clean expert actions.
        noise: std of the small noise on every executed step (see `ScriptedExpert`).
        progress: show a tqdm bar.
        batch_size: environments stepped together.
        clutter: background clutter of the rendered frames (see `TabletopVecEnv`).
    """
    if episodes_per_task < 1 or batch_size < 1:
        raise ValueError(f"episodes_per_task {episodes_per_task} and batch_size {batch_size} must be >= 1")
    rng = np.random.default_rng(seed)
    expert = ScriptedExpert(seed, noise=noise, perturb_prob=perturb_prob)
    slots = [(task, i) for task in tasks for i in range(episodes_per_task)]
    pending = list(range(len(slots)))
    out: list[Episode | None] = [None] * len(slots)
    budget = _MAX_ATTEMPTS_PER_EPISODE * len(slots)
    with tqdm(total=len(slots), desc="expert episodes", disable=not progress) as bar:
        while pending:
            batch, pending = pending[:batch_size], pending[batch_size:]
            budget -= len(batch)
            seeds = rng.integers(0, EVAL_SEED_BASE, size=len(batch)).tolist()
            episodes = _rollout([slots[j][0] for j in batch], seeds, expert, image_size, clutter)
            for j, episode in zip(batch, episodes):
                if episode.success:
                    out[j] = episode
                    bar.update()
                else:
                    pending.append(j)
            if pending and budget <= 0:
                raise RuntimeError(f"the scripted expert failed {len(pending)} episodes too often; is a task unsolvable?")
    return out


def _rollout(tasks: list[TaskSpec], seeds: list[int], expert: ScriptedExpert, image_size: int,
             clutter: float) -> list[Episode]:
    env = TabletopVecEnv(tasks, image_size, clutter)
    obs = env.reset(seeds)
    images, ee, states, labels = [obs.image], [obs.ee_pos], [env.privileged_state()], []
    while not env.done.all():
        label, executed = expert.act(env)
        obs, _, _ = env.step(executed)
        images.append(obs.image)
        ee.append(obs.ee_pos)
        states.append(env.privileged_state())
        labels.append(label)
    images, ee, states, labels = (np.stack(x, 1) for x in (images, ee, states, labels))  # (B, T_max, ...)
    episodes = []
    for b, (task, s) in enumerate(zip(tasks, seeds)):
        n = int(obs.step[b]) + 1
        # Frames after an env's last step are repeats and its labels there are meaningless.
        actions = np.concatenate([labels[b, : n - 1], STOP_ACTION[None]])
        episodes.append(
            Episode(
                frames=images[b, :n].copy(), instruction=task.instruction, task_index=task.global_index, suite=task.suite,
                task_name=task.name, actions=actions.astype(np.float32), ee_pos=ee[b, :n].copy(), env_state=states[b, :n].copy(),
                success=bool(env.success[b]), seed=s,
            )
        )
    return episodes
