"""A split's frames in memory, and (episode, t) -> flat frame index.

Stages that train on pixels (vq, lme, lam) or build token caches read frames through this;
the flat order is the dataset's own ``index`` order (episode by episode), so token caches
built here line up with the dataset's frame indices. Frames are decoded on first access only:
pre-training and fine-tuning need just the index when their latent caches already exist.
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from cowvla.data.lerobot import LeRobotDataset
from cowvla.data.samplers import frame_rows


class SplitFrames:
    """All frames of one split.

    Attributes:
        frames: ``(N, H, W, 3)`` uint8, episode after episode (decoded on first access).
        offsets: ``(E + 1,)`` start of each episode in ``frames`` (``offsets[-1] == N``).
        dataset: the dataset they came from (instructions, actions, task indices).
    """

    def __init__(self, dataset: LeRobotDataset, progress: bool = True):
        self.dataset, self.progress = dataset, progress
        self.offsets = np.concatenate([[0], np.cumsum(dataset.episode_lengths)]).astype(np.int64)
        self._views: dict[str, np.ndarray] = {}

    @cached_property
    def frames(self) -> np.ndarray:
        ds = self.dataset
        frames = np.empty((int(self.offsets[-1]), *ds.image_shape), dtype=np.uint8)
        for e in tqdm(range(ds.num_episodes), desc=f"decode {ds.root.name}", disable=not self.progress, leave=False):
            frames[self.offsets[e] : self.offsets[e + 1]] = ds.frames(e, np.arange(ds.episode_lengths[e]))
        return frames

    def view(self, name: str) -> np.ndarray:
        """``(N, H, W, 3)`` uint8 frames of a further camera view (`LeRobotDataset.view_names`), in the
        same flat order as `frames` (decoded on first access)."""
        if name not in self._views:
            ds = self.dataset
            shape = tuple(ds.features[f"observation.images.{name}"]["shape"]) if name in ds.view_names else ()
            frames = np.empty((int(self.offsets[-1]), *shape), dtype=np.uint8)
            for e in tqdm(range(ds.num_episodes), desc=f"decode {ds.root.name}/{name}", disable=not self.progress, leave=False):
                frames[self.offsets[e] : self.offsets[e + 1]] = ds.frames(e, np.arange(ds.episode_lengths[e]), view=name)
            self._views[name] = frames
        return self._views[name]

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def rows(self, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """``(M, K)`` flat frame indices of ``steps`` after each (episode, t), clamped at the episode end."""
        return frame_rows(self.lengths, starts, steps)


def load_split(root: Path, progress: bool = True) -> SplitFrames:
    return SplitFrames(LeRobotDataset(root), progress)


def to_tensor(frames: np.ndarray) -> torch.Tensor:
    """uint8 ``(..., H, W, 3)`` → float ``(..., 3, H, W)`` in [-1, 1]."""
    x = torch.from_numpy(np.ascontiguousarray(frames)).float().div_(127.5).sub_(1.0)
    return x.movedim(-1, -3)


def to_uint8(images: torch.Tensor) -> np.ndarray:
    """float ``(..., 3, H, W)`` in [-1, 1] → uint8 ``(..., H, W, 3)``."""
    x = ((images.detach().float().clamp(-1, 1) + 1.0) * 127.5).round().to(torch.uint8)
    return x.movedim(-3, -1).cpu().numpy()
