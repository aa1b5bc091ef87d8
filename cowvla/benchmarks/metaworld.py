"""Meta-World (Yu et al. 2019; ``metaworld`` 3.1.1) behind the benchmark contract.

A Sawyer arm in MuJoCo, 50 manipulation tasks, each with a scripted policy shipped in the
package (`metaworld.policies`). Suites are named lists of Meta-World task names in the
benchmark config (``benchmark.tasks``): ``metaworld_mt10`` has one suite ``mt10`` (Meta-World's
MT10, its own order), ``metaworld_mt50`` LeRobot's four difficulty groups ``easy`` /
``medium`` / ``hard`` / ``very_hard``. Every task's instruction is one sentence of
``benchmark.instructions``; the tasks there but in no chosen suite appear only in the
action-free ``video`` split (``play_episodes_per_task`` each), as the tabletop's play tasks do.

Actions are Meta-World's 4-D ``(dx, dy, dz, grip)`` in [-1, 1] (grip +1 closes);
proprioception (``observation.state``) is the end-effector position and the gripper opening,
LeRobot's 4-D state; the privileged state (``observation.environment_state``) is Meta-World's
39-D observation with the goal visible, what its scripted policies read. Initial states are
integers: state ``s`` is task ``s % 50`` of ``metaworld.MT1(name, seed=s // 50)``, Meta-World's
own sampler of 50 object and goal positions per seed; the evaluation states are 0..49, the
validation states 50..99, the training data's far above. An episode runs to Meta-World's step
limit (500) and ends at the first step whose ``info["success"]`` is set.

Render settings are benchmark config and so part of the data stage's key: ``image_size``,
``views`` (Meta-World camera names, the main one first), ``shadows`` and ``offsamples``.
The simulator is the optional ``metaworld`` package (``pip install -e .[metaworld]``;
``make metaworld-deps`` also installs Debian's ``libosmesa6`` for ``MUJOCO_GL=osmesa``);
`cowvla.benchmarks.metaworld_sim` holds everything that imports it.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cowvla.benchmarks.base import Benchmark, TaskSpec, TrainingData
from cowvla.benchmarks.metaworld_spec import (
    ACTION_DIM, CAMERAS, GRIPPER_OPEN, MAX_IMAGE_SIZE, MIN_IMAGE_SIZE, SPLIT_STATES, STATE_SEGMENTS, STATES_PER_SEED,
)
from cowvla.errors import UserError

INSTALL_HINT = "install it with `make metaworld-deps` (pip install -e .[metaworld] and Debian's libosmesa6)"


def missing_simulator() -> str | None:
    """Why Meta-World cannot run here (its package is not installed), or None."""
    if importlib.util.find_spec("metaworld") is None:
        return f"the Meta-World simulator (import name 'metaworld') is not installed; {INSTALL_HINT}"
    return None


class MetaWorldBenchmark(Benchmark):
    """Meta-World's tasks in the suites the config names.

    Parameters:
        name: the benchmark config's name (``metaworld_mt10`` ...).
        tasks: suite -> Meta-World task names (``reach-v3`` ...), in order.
        instructions: Meta-World task name -> its instruction sentence; every task of ``tasks``
            has one, and the others are the play tasks of the action-free video.
        views: camera names, the main one first.
        shadows: render the scene's shadow map (MuJoCo's ``vis.quality.shadowsize``; off: 0).
        offsamples: multisampling of offscreen frames (MuJoCo's ``vis.quality.offsamples``).
    """

    action_dim = ACTION_DIM
    baselines = ("scripted", "expert_chunks", "random", "replay", "state_bc", "pixel_bc")
    state_segments = STATE_SEGMENTS

    def __init__(self, name: str, tasks: Mapping[str, Sequence[str]], instructions: Mapping[str, str],
                 views: Sequence[str] = ("corner4",), shadows: bool = False, offsamples: int = 0):
        self.name = name
        self.suite_tasks = {suite: list(names) for suite, names in tasks.items()}
        self.suites = tuple(self.suite_tasks)
        self.instructions = dict(instructions)
        self.views = tuple(views)
        self.shadows, self.offsamples = shadows, offsamples
        # A task's global index is its place in the instruction table: stable across suites and splits.
        self._global_index = {task: i for i, task in enumerate(self.instructions)}

    @classmethod
    def from_config(cls, cfg: Any) -> "MetaWorldBenchmark":
        return cls(cfg.name, {k: list(v) for k, v in cfg.tasks.items()}, dict(cfg.instructions), list(cfg.views),
                   bool(cfg.shadows), int(cfg.offsamples))

    @classmethod
    def suite_sizes(cls, cfg: Any) -> dict[str, int]:
        return {suite: len(names) for suite, names in (cfg.benchmark.tasks or {}).items()}

    @classmethod
    def check_config(cls, cfg: Any) -> None:
        bench = cfg.benchmark
        instructions = dict(bench.instructions or {})
        _check(bool(bench.tasks), "benchmark.tasks: expected suite -> Meta-World task names (see conf/benchmark/metaworld_mt10.yaml)")
        for suite, names in bench.tasks.items():
            for name in names:
                _check(name in instructions, f"benchmark.tasks.{suite}: unknown task {name!r}; expected Meta-World task "
                                             f"names with an instruction in benchmark.instructions: {', '.join(instructions)}")
        views = list(bench.views or [])
        _check(len(views) > 0 and len(set(views)) == len(views) and set(views) <= set(CAMERAS),
               f"benchmark.views={views}: expected distinct Meta-World cameras, some of {', '.join(CAMERAS)}")
        _check(MIN_IMAGE_SIZE <= bench.image_size <= MAX_IMAGE_SIZE,
               f"benchmark.image_size={bench.image_size}: expected {MIN_IMAGE_SIZE}..{MAX_IMAGE_SIZE} "
               f"(square frames, at most Meta-World's own {MAX_IMAGE_SIZE} px)")
        _check(bench.shadows is not None, "benchmark.shadows: expected true or false")
        _check(bench.offsamples is not None and bench.offsamples >= 0,
               f"benchmark.offsamples={bench.offsamples}: expected a multisample count >= 0 (0: off)")
        _check(bench.action_noise is not None and bench.action_noise >= 0,
               f"benchmark.action_noise={bench.action_noise}: expected a standard deviation >= 0")
        for key in ("video_episodes_per_task", "play_episodes_per_task", "demos_per_task"):
            value = bench[key]
            _check(value is not None and value >= 0, f"benchmark.{key}={value}: expected a number of episodes >= 0")
        _check(cfg.data.source is None, f"data.source={cfg.data.source}: Meta-World's data comes from its scripted "
                                        "policies; expected null")
        _check(cfg.eval.episodes_per_task <= STATES_PER_SEED,
               f"eval.episodes_per_task={cfg.eval.episodes_per_task}: Meta-World's benchmark has {STATES_PER_SEED} "
               f"fixed initial states per task; expected 1..{STATES_PER_SEED}")
        # Every stage needs the simulator (the data too), so a missing one stops the command here.
        reason = missing_simulator()
        _check(reason is None, f"benchmark={bench.name}: {reason}")

    def simulator_missing(self) -> str | None:
        return missing_simulator()

    def _simulator(self):
        reason = self.simulator_missing()
        if reason is not None:
            raise UserError(f"benchmark={self.name}: {reason}")
        from cowvla.benchmarks import metaworld_sim

        return metaworld_sim

    def task_spec(self, suite: str, index: int, name: str) -> TaskSpec:
        return TaskSpec(suite, index, name.removesuffix("-v3").replace("-", "_"), self.instructions[name], (),
                        self._simulator().max_steps(name), self._global_index[name])

    def tasks(self, suites: Sequence[str], task_indices: Mapping[str, Sequence[int]] | None = None) -> list[TaskSpec]:
        out = []
        for suite in suites:
            if suite not in self.suite_tasks:
                raise ValueError(f"unknown suite {suite!r}; expected one of {', '.join(self.suites)}")
            chosen = (task_indices or {}).get(suite)
            indices = range(len(self.suite_tasks[suite])) if chosen is None else chosen
            out.extend(self.task_spec(suite, i, self.suite_tasks[suite][i]) for i in indices)
        return out

    def play_tasks(self, chosen: Sequence[TaskSpec]) -> list[TaskSpec]:
        """The instruction table's tasks outside ``chosen``: seen only in action-free video."""
        used = {t.global_index for t in chosen}
        return [self.task_spec("play", i, name) for i, name in enumerate(n for n in self.instructions
                                                                          if self._global_index[n] not in used)]

    def metaworld_name(self, task: TaskSpec) -> str:
        return list(self.instructions)[task.global_index]

    def initial_states(self, task: TaskSpec, n: int, split: str = "eval") -> list[int]:
        if not 1 <= n <= STATES_PER_SEED:
            raise ValueError(f"{n} initial states asked of task {task.suite}/{task.name}; it has {STATES_PER_SEED}")
        return list(range(SPLIT_STATES[split], SPLIT_STATES[split] + n))

    def make_env(self, tasks: Sequence[TaskSpec], image_size: int):
        sim = self._simulator()
        return sim.MetaWorldVecEnv(tasks, [self.metaworld_name(t) for t in tasks], sim.RenderSettings(
            image_size, self.views, self.shadows, self.offsamples))

    def idle_action(self) -> np.ndarray:
        return np.array([0.0, 0.0, 0.0, GRIPPER_OPEN], dtype=np.float32)

    def frames(self, obs) -> np.ndarray:
        return obs.views

    def scripted_policy(self, seed: int):
        return self._simulator().ScriptedMetaWorldPolicy()

    def expert_lookahead(self):
        return self._simulator().expert_lookahead

    def training_data(self, cfg: Any, progress: bool = True) -> TrainingData:
        return self._simulator().training_data(self, cfg, progress)


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise UserError(message)
