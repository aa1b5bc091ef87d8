"""One recorded episode: the unit the benchmark produces and the dataset stores.

Every split (action-free `video`, action-labelled `demos`, non-robot `generic`) is a list of
these; the LeRobot-format writer and reader round-trip them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Episode:
    """A single trajectory.

    Parameters:
        frames: ``(T, H, W, 3)`` uint8 RGB frames, exactly as the environment rendered them.
        instruction: natural-language instruction ("" for non-robot generic video).
        task_index: global task id (index into the dataset's task table).
        suite: benchmark suite name (``spatial``/``object``/``goal``/``long``, ``play`` or ``generic``).
        task_name: short stable task name.
        actions: ``(T, A)`` float32 actions in [-1, 1], ``actions[t]`` taken after seeing
            ``frames[t]``; ``None`` for action-free video.
        ee_pos: ``(T, 2)`` float32 end-effector position in pixels (x, y); ``None`` when unknown.
        env_state: ``(T, D)`` float32 privileged simulator state (LeRobot's
            ``observation.environment_state``); ``None`` when not recorded.
        success: whether the episode ended in success (``False`` when not applicable).
        seed: the initial-state seed the episode started from.
    """

    frames: np.ndarray
    instruction: str
    task_index: int
    suite: str
    task_name: str
    actions: np.ndarray | None = None
    ee_pos: np.ndarray | None = None
    env_state: np.ndarray | None = None
    success: bool = False
    seed: int = 0

    def __post_init__(self) -> None:
        if self.frames.ndim != 4 or self.frames.shape[-1] != 3 or self.frames.dtype != np.uint8:
            raise ValueError(f"frames must be (T, H, W, 3) uint8, got {self.frames.shape} {self.frames.dtype}")
        n = len(self.frames)
        for name in ("actions", "ee_pos", "env_state"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"{name} has {len(value)} rows but the episode has {n} frames")

    @property
    def length(self) -> int:
        return len(self.frames)
