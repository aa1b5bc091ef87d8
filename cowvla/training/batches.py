"""Deterministic batch order: the batch at step ``s`` is a pure function of (seed, s).

So the data position of a checkpoint is just its step, and a resumed run sees exactly the
batches an uninterrupted one would. Under DDP each rank takes its slice of the global batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Draw:
    """One step's items: ``indices`` into the dataset and, for each, ``passes``: how many full
    passes over the dataset came before it (its epoch). Augmentation keyed by (seed, index,
    pass) is fresh on every pass and still the same in a resumed or a distributed run."""

    indices: np.ndarray
    passes: np.ndarray


class BatchOrder:
    """Epoch-wise shuffled indices into a dataset of ``size`` items."""

    def __init__(self, size: int, batch_size: int, seed: int, rank: int = 0, world_size: int = 1):
        if size <= 0:
            raise ValueError("cannot draw batches from an empty dataset")
        self.size, self.batch_size, self.seed = size, batch_size, seed
        self.rank, self.world_size = rank, world_size
        self._epoch, self._perm = -1, np.arange(0)

    def _permutation(self, epoch: int) -> np.ndarray:
        if epoch != self._epoch:
            self._epoch = epoch
            self._perm = np.random.default_rng([self.seed, epoch]).permutation(self.size)
        return self._perm

    def draw(self, step: int) -> Draw:
        """The global batch of ``step`` (wrapping across epochs), this rank's share of it."""
        start = step * self.batch_size
        indices = np.empty(self.batch_size, dtype=np.int64)
        passes = np.empty(self.batch_size, dtype=np.int64)
        for i in range(self.batch_size):
            passes[i], pos = divmod(start + i, self.size)
            indices[i] = self._permutation(passes[i])[pos]
        share = slice(self.rank, None, self.world_size)
        return Draw(indices[share], passes[share])
