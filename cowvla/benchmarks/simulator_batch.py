"""The episode bookkeeping of a batch of physics simulators stepped one after another.

LIBERO's and Meta-World's environments step one scene at a time, so their `VecEnv` is a loop over
single simulators. What the loop keeps is the same for both: each member's step count, whether it
has succeeded, and whether it is done (success, or its task's step limit), after which it is frozen
until the next reset. Success is these benchmarks' only measure. A subclass resets and steps one
member and builds the observation; this base does the rest.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from cowvla.envs.task import TaskSpec


class SimulatorBatch(ABC):
    """A batch of single-scene simulators, one task each (the `VecEnv` contract).

    Subclasses set `simulator` (a name for errors), `action_dim` and `action_dtype`, and implement
    `_reset_members`, `_step_member` and `_observation`.
    """

    simulator: str
    action_dim: int
    action_dtype: type = np.float64

    def __init__(self, tasks: Sequence[TaskSpec]):
        if len(tasks) == 0:
            raise ValueError(f"tasks is empty; expected at least one {self.simulator} task")
        self.tasks, self.num_envs = tuple(tasks), len(tasks)
        self.max_steps = np.array([t.max_steps for t in tasks])

    @abstractmethod
    def _reset_members(self, initial_states: Sequence[Any]) -> None:
        """Put every member at its initial state."""

    @abstractmethod
    def _step_member(self, member: int, action: np.ndarray) -> bool:
        """Apply one action to one member; whether its task is solved now."""

    @abstractmethod
    def _observation(self):
        """The batch's observation now."""

    def reset(self, initial_states: Sequence[Any]):
        if len(initial_states) != self.num_envs:
            raise ValueError(f"reset got {len(initial_states)} initial states for {self.num_envs} environments")
        self._reset_members(initial_states)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._success = np.zeros(self.num_envs, dtype=bool)
        self._done = np.zeros(self.num_envs, dtype=bool)
        return self._observation()

    def step(self, actions: np.ndarray):
        """``(B, action_dim)`` actions -> observation, success ``(B,)``, done ``(B,)``; finished
        members are frozen."""
        actions = np.asarray(actions, dtype=self.action_dtype)
        if actions.shape != (self.num_envs, self.action_dim) or not np.isfinite(actions).all():
            raise ValueError(f"actions have shape {actions.shape}; expected finite ({self.num_envs}, {self.action_dim})")
        for b in np.flatnonzero(~self._done):
            self._success[b] |= bool(self._step_member(int(b), actions[b]))
            self._steps[b] += 1
        self._done |= self._success | (self._steps >= self.max_steps)
        return self._observation(), self._success.copy(), self._done.copy()

    @property
    def done(self) -> np.ndarray:
        return self._done.copy()

    @property
    def success(self) -> np.ndarray:
        return self._success.copy()

    def measures(self) -> dict[str, np.ndarray]:
        """Success is the only measure: progress is 0 or 1, grasp and distance unknown (NaN)."""
        nan = np.full(self.num_envs, np.nan)
        return {"progress": self._success.astype(float), "grasped_target": nan, "final_distance": nan.copy()}
