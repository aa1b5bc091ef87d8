"""LIBERO as its files and its simulator both present it: suites, views, actions, frames.

The leaf that the benchmark (`cowvla.benchmarks.libero`), its simulator (`libero_sim`) and the
demo importer (`libero_import`) share, so none of them imports another for a constant. robosuite
renders both views upside down, so every frame, recorded or live, goes through `upright`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

SUITES = ("spatial", "object", "goal", "long")
LIBERO_SUITES = {"spatial": "libero_spatial", "object": "libero_object", "goal": "libero_goal", "long": "libero_10"}
VIEWS = ("agentview", "wrist")
ACTION_DIM = 7
GRIPPER_OPEN = -1.0
FPS = 20  # LIBERO's control frequency
STATE_NAMES = ["ee_x", "ee_y", "ee_z", "gripper_left", "gripper_right"]


@dataclass
class LiberoObservation:
    """What a policy sees of a batch of LIBERO environments.

    Parameters:
        image: ``(B, H, W, 3)`` uint8 third-person view, upright, resized.
        wrist_image: ``(B, H, W, 3)`` uint8 wrist view, likewise.
        state: ``(B, 5)`` float32 end-effector position and the two gripper finger positions.
        step: ``(B,)`` int, policy steps taken in the current episode (the settling wait not counted).
    """

    image: np.ndarray
    wrist_image: np.ndarray
    state: np.ndarray
    step: np.ndarray

    def main_views(self, members: Sequence[int]) -> np.ndarray:
        return self.image[list(members)]


def upright(frames: np.ndarray) -> np.ndarray:
    """Rotate ``(..., H, W, 3)`` frames by 180°: robosuite's offscreen renders come out upside down."""
    return np.ascontiguousarray(frames[..., ::-1, ::-1, :])


def resize(frames: np.ndarray, image_size: int) -> np.ndarray:
    """``(T, H, W, 3)`` uint8 -> ``(T, image_size, image_size, 3)`` (area filter when shrinking)."""
    if frames.shape[1:3] == (image_size, image_size):
        return frames
    shrink = image_size < frames.shape[1]
    method = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    return np.stack([cv2.resize(f, (image_size, image_size), interpolation=method) for f in frames])


def suite_of(libero_suite: str) -> str:
    """Our suite name for a LIBERO suite folder name (``libero_10`` -> ``long``); others unchanged."""
    return {v: k for k, v in LIBERO_SUITES.items()}.get(libero_suite, libero_suite)
