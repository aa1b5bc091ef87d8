"""One recorded episode: the unit the benchmark produces and the dataset stores.

Every split (action-free `video`, action-labelled `demos`, non-robot `generic`) is a list of
these; the LeRobot-format writer and reader round-trip them exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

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
        ee_pos: ``(T, D)`` float32 proprioception (LeRobot's ``observation.state``): the tabletop's
            end-effector position in pixels (x, y), LIBERO's end-effector position and gripper
            state; ``None`` when unknown.
        env_state: ``(T, D)`` float32 privileged simulator state (LeRobot's
            ``observation.environment_state``); ``None`` when not recorded.
        success: whether the episode ended in success (``False`` when not applicable).
        seed: the initial-state seed the episode started from.
        views: further camera views, name -> ``(T, H, W, 3)`` uint8 frames of the same steps
            (e.g. LIBERO's wrist camera); ``frames`` is the main view.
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
    views: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, frames in {"frames": self.frames, **{f"views[{k!r}]": v for k, v in self.views.items()}}.items():
            if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
                raise ValueError(f"{name} must be (T, H, W, 3) uint8, got {frames.shape} {frames.dtype}")
            if len(frames) != len(self.frames):
                raise ValueError(f"{name} has {len(frames)} frames but the episode has {len(self.frames)}")
        n = len(self.frames)
        for name in ("actions", "ee_pos", "env_state"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"{name} has {len(value)} rows but the episode has {n} frames")

    @property
    def length(self) -> int:
        return len(self.frames)
