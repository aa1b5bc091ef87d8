"""The built-in tabletop benchmark: a small, fast, LIBERO-shaped world for CPU experiments.

Four suites of ten language-conditioned tasks (``spatial``, ``object``, ``goal``, ``long``)
plus ``play`` tasks for action-free video; a top-down 2-D table with a visible two-link arm
over a static cluttered background; continuous actions ``(dx, dy, grip)`` in [-1, 1]
(``ACTION_DIM = 3``); a scripted expert with DART-style perturbations; fixed evaluation
seeds; batched stepping; and a generic moving-shapes video set.

    from cowvla.envs.tabletop import get_task, eval_seeds, TabletopVecEnv, ScriptedExpert
    task = get_task("goal", 0)
    env = TabletopVecEnv([task] * 4, image_size=64)
    obs = env.reset(eval_seeds("goal", 0, n=4))
"""

from cowvla.envs.tabletop.collect import collect_episodes
from cowvla.envs.tabletop.env import Observation, TabletopVecEnv
from cowvla.envs.tabletop.expert import ScriptedExpert
from cowvla.envs.tabletop.generic import generic_videos
from cowvla.envs.tabletop.state import STATE_DIM, STATE_SEGMENTS, privileged_state
from cowvla.envs.tabletop.tasks import SUITES, TaskSpec, all_tasks, eval_seeds, get_task, get_tasks, play_tasks, suite_tasks, validation_seeds
from cowvla.envs.tabletop.world import ACTION_DIM

__all__ = [
    "ACTION_DIM", "STATE_DIM", "STATE_SEGMENTS", "SUITES", "Observation", "ScriptedExpert", "TabletopVecEnv", "TaskSpec", "all_tasks",
    "collect_episodes", "eval_seeds", "generic_videos", "get_task", "get_tasks", "play_tasks", "privileged_state",
    "suite_tasks", "validation_seeds",
]
