"""LIBERO (Liu et al. 2023) behind the benchmark contract: imported demos, the real simulator.

Suites ``spatial``/``object``/``goal``/``long`` are LIBERO's ``libero_spatial``,
``libero_object``, ``libero_goal`` and ``libero_10``, ten tasks each. Two camera views,
third-person (``agentview``) then wrist (``wrist``); robosuite renders both upside down, so
every frame, recorded or live, goes through one function (`libero_format.upright`). Actions
are 7-D: end-effector delta position and rotation in [-1, 1] and the gripper, LIBERO's sign:
-1 opens, +1 closes. Proprioception is the end-effector position and
the two gripper finger positions. Training data is a dataset made by ``cowvla data import
libero`` (``data.source``); the simulator is the optional ``libero`` package
(``pip install -e .[libero]``, rendering on the CPU with ``MUJOCO_GL=osmesa``).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cowvla.benchmarks.base import Benchmark, TaskSpec, TrainingData
from cowvla.benchmarks.libero_format import ACTION_DIM, GRIPPER_OPEN, LIBERO_SUITES, SUITES, VIEWS
from cowvla.errors import UserError

INSTALL_HINT = "pip install -e .[libero] and make libero-deps (MUJOCO_GL=osmesa needs Debian's libosmesa6)"


class LiberoBenchmark(Benchmark):
    """LIBERO's four evaluation suites.

    Parameters:
        views: camera views of every keyframe, a prefix-free subset of ``agentview, wrist``
            with ``agentview`` first.
        max_steps: suite -> step limit (the published evaluations: 220, 280, 300, 520).
        settle_steps: no-op steps after a reset, while objects settle, before the policy acts.
    """

    name = "libero"
    suites = SUITES
    action_dim = ACTION_DIM
    baselines = ("random", "replay")

    def __init__(self, views: Sequence[str] = VIEWS, max_steps: Mapping[str, int] | None = None,
                 settle_steps: int = 10):
        self.views = tuple(views)
        self.max_steps = dict(max_steps or {"spatial": 220, "object": 280, "goal": 300, "long": 520})
        self.settle_steps = settle_steps
        self._pool = None  # built simulator environments, reused across batches

    @classmethod
    def from_config(cls, cfg: Any) -> "LiberoBenchmark":
        return cls(list(cfg.views), dict(cfg.max_steps), cfg.settle_steps)

    @classmethod
    def check_config(cls, cfg: Any) -> None:
        bench = cfg.benchmark
        views = list(bench.views or [])
        if not views or views[0] != VIEWS[0] or len(set(views)) != len(views) or not set(views) <= set(VIEWS):
            raise UserError(f"benchmark.views={views}: expected agentview first, then optionally wrist")
        missing = sorted(set(SUITES) - set(bench.max_steps or {}))
        if missing:
            raise UserError(f"benchmark.max_steps: no step limit for suites {missing}; expected one per suite of {list(SUITES)}")
        if bench.settle_steps is None:
            raise UserError(f"benchmark.settle_steps={bench.settle_steps}: expected a number of no-op steps >= 0")
        source = cfg.data.source
        if source is not None and not (Path(source) / "meta" / "info.json").is_file():
            raise UserError(f"data.source={source}: no imported dataset (meta/info.json missing); expected a folder "
                            "made by `cowvla data import libero FILE... --out DIR`")

    def simulator_missing(self) -> str | None:
        if importlib.util.find_spec("libero") is None:
            return f"the LIBERO simulator (import name 'libero') is not installed; {INSTALL_HINT}"
        return None

    def _simulator(self):
        reason = self.simulator_missing()
        if reason is not None:
            raise UserError(f"benchmark={self.name}: {reason}")
        from cowvla.benchmarks import libero_sim

        return libero_sim

    def tasks(self, suites: Sequence[str], task_indices: Mapping[str, Sequence[int]] | None = None) -> list[TaskSpec]:
        sim = self._simulator()
        tasks = []
        for suite in suites:
            if suite not in SUITES:
                raise ValueError(f"unknown suite {suite!r}; expected one of {', '.join(SUITES)}")
            chosen = sim.suite_tasks(LIBERO_SUITES[suite], suite, self.max_steps[suite], SUITES.index(suite))
            if task_indices is not None and task_indices.get(suite) is not None:
                chosen = [chosen[i] for i in task_indices[suite]]
            tasks.extend(chosen)
        return tasks

    def initial_states(self, task: TaskSpec, n: int, split: str = "eval") -> list[int]:
        """Indices into the task's official initial states (50 each); LIBERO has no validation set,
        so ``validation`` takes them from the end, disjoint from the first ``n`` when n <= 25."""
        total = self._simulator().num_initial_states(LIBERO_SUITES[task.suite], task.index)
        if not 1 <= n <= total:
            raise ValueError(f"{n} initial states asked of task {task.suite}/{task.name}; it has {total}")
        return list(range(n)) if split == "eval" else list(range(total - n, total))

    def make_env(self, tasks: Sequence[TaskSpec], image_size: int):
        sim = self._simulator()
        self._pool = self._pool or sim.EnvPool()
        return sim.LiberoVecEnv(tasks, image_size, self.views, self.settle_steps,
                                [LIBERO_SUITES[t.suite] for t in tasks], self._pool)

    def shadow_cost(self, suite: str) -> dict:
        """What the shadow map costs a step of the suite's first task (`libero_sim.shadow_cost`)."""
        return self._simulator().shadow_cost(LIBERO_SUITES[suite], 0)

    def idle_action(self) -> np.ndarray:
        return np.array([0, 0, 0, 0, 0, 0, GRIPPER_OPEN], dtype=np.float32)

    def frames(self, obs) -> np.ndarray:
        return np.stack([obs.image, *([obs.wrist_image] if "wrist" in self.views else [])], axis=1)

    def training_data(self, cfg: Any, progress: bool = True) -> TrainingData:
        from cowvla.benchmarks.libero_import import imported_splits

        if cfg.data.source is None:
            raise UserError(f"benchmark={cfg.benchmark.name}: data.source is null; expected a dataset made by "
                            "`cowvla data import libero FILE... --out DIR` (data.source=DIR)")
        return imported_splits(cfg.data.source, cfg.benchmark, self.views, progress)
