"""`TabletopVecEnv`: a batch of tabletop environments stepped together.

Each environment runs its own task from its own seed; dynamics and success predicates are
vectorised numpy, rendering is one OpenCV pass per environment. An environment that is done
(success or step limit) is frozen: its actions are ignored and its last frame repeats, so a
batch can run until every member has finished.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from cowvla.envs.tabletop.layout import sample_initial_state
from cowvla.envs.tabletop.state import privileged_state
from cowvla.envs.tabletop.render import FrameRenderer, check_image_size, static_layer, to_pixels
from cowvla.envs.tabletop.tasks import TaskSpec, layout_of
from cowvla.envs.tabletop.world import ACTION_DIM, Goals, WorldState, apply_actions, goal_status

_RESET_IDS = itertools.count()


@dataclass
class Observation:
    """What a policy sees, batched.

    Parameters:
        image: ``(B, H, W, 3)`` uint8 RGB.
        ee_pos: ``(B, 2)`` float32 end-effector ``(x, y)`` in pixels (pixel-centre convention:
            rounding gives the pixel it lies in); exact, usable as proprioception.
        arm_mask: ``(B, H, W)`` bool, pixels the arm and gripper touch, anti-aliased edges
            included (ground truth: where the arm's motion shows).
        step: ``(B,)`` int, steps taken in the current episode.
    """

    image: np.ndarray
    ee_pos: np.ndarray
    arm_mask: np.ndarray
    step: np.ndarray

    def main_views(self, members: Sequence[int]) -> np.ndarray:
        return self.image[list(members)]


class TabletopVecEnv:
    """A batch of environments, one task each.

    Parameters:
        tasks: one registered `TaskSpec` per environment (repeats allowed).
        image_size: square render size in pixels, 32..224 (64 by default).
        clutter: how much background clutter is drawn, 0 (a plain table) .. 1 (the full clutter).
    """

    def __init__(self, tasks: Sequence[TaskSpec], image_size: int = 64, clutter: float = 1.0):
        if not 0.0 <= clutter <= 1.0:
            raise ValueError(f"clutter {clutter} out of range; expected 0..1")
        if len(tasks) == 0:
            raise ValueError("tasks is empty; expected at least one TaskSpec")
        self._layouts = [layout_of(t) for t in tasks]
        self.tasks = tuple(tasks)
        self.image_size = check_image_size(image_size)
        self.clutter = float(clutter)
        self.num_envs = len(tasks)
        self.max_steps = np.array([t.max_steps for t in tasks])
        self._renderer = FrameRenderer(self.image_size)
        self.state: WorldState | None = None
        self.goals: Goals | None = None
        self.seeds: np.ndarray | None = None
        self.reset_id = -1  # changes on every reset of any env, so per-episode plans can tell

    def reset(self, seeds: Sequence[int]) -> Observation:
        """Start a new episode in every environment; the same seed gives the same initial state."""
        seeds = list(seeds)
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} environments; expected one per environment")
        if not all(isinstance(s, (int, np.integer)) and 0 <= s < 2**63 for s in seeds):
            raise ValueError(f"seeds must be non-negative integers, got {seeds}")
        parts = [sample_initial_state(lay, int(s), t.global_index) for lay, s, t in zip(self._layouts, seeds, self.tasks)]
        self.state = WorldState.concat([p[0] for p in parts])
        self.goals = Goals.concat([p[1] for p in parts])
        self.seeds = np.array(seeds, dtype=np.int64)
        self.reset_id = next(_RESET_IDS)
        self._static = np.stack([static_layer(lay.scene, self.state, b, self.image_size, self.clutter) for b, lay in enumerate(self._layouts)])
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._success = np.zeros(self.num_envs, dtype=bool)
        self._done = np.zeros(self.num_envs, dtype=bool)
        s = self.image_size
        self._image = np.empty((self.num_envs, s, s, 3), dtype=np.uint8)
        self._mask = np.empty((self.num_envs, s, s), dtype=np.uint8)
        self._renderer.render(self._static, self.state, np.arange(self.num_envs), self._image, self._mask)
        return self._observation()

    def step(self, actions: np.ndarray) -> tuple[Observation, np.ndarray, np.ndarray]:
        """Apply ``(B, ACTION_DIM)`` actions; returns the observation, success ``(B,)`` and done ``(B,)``."""
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, ACTION_DIM):
            raise ValueError(f"actions have shape {actions.shape}; expected ({self.num_envs}, {ACTION_DIM})")
        if not np.isfinite(actions).all():
            raise ValueError("actions contain NaN or Inf; expected finite values in [-1, 1]")
        active = ~self._done
        apply_actions(self.state, actions, active)
        self._steps += active
        self._success |= active & self.goal_status().all(1)
        self._done |= self._success | (self._steps >= self.max_steps)
        # New arrays each step: callers may keep observations; frozen envs keep their frame.
        self._image, self._mask = self._image.copy(), self._mask.copy()
        self._renderer.render(self._static, self.state, np.flatnonzero(active), self._image, self._mask)
        return self._observation(), self._success.copy(), self._done.copy()

    def goal_status(self) -> np.ndarray:
        """``(B, MAX_SUBGOALS)`` bool: which of each task's predicates hold now (unused slots are true)."""
        return goal_status(self.state, self.goals)

    def privileged_state(self) -> np.ndarray:
        """``(B, STATE_DIM)`` float32: the true state as `cowvla.envs.tabletop.state` flattens it."""
        return privileged_state(self.state, self.goals)

    @property
    def done(self) -> np.ndarray:
        """``(B,)`` bool: finished (success or step limit)."""
        return self._done.copy()

    @property
    def success(self) -> np.ndarray:
        """``(B,)`` bool: the task was completed."""
        return self._success.copy()

    def _observation(self) -> Observation:
        return Observation(
            image=self._image,
            ee_pos=to_pixels(self.state.ee, self.image_size).astype(np.float32),
            arm_mask=self._mask.astype(bool),
            step=self._steps.copy(),
        )
