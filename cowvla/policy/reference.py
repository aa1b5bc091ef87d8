"""The reference policies (`StateBC`, `PixelBC`) in the evaluator's policy contract.

Like the VLA policy they decide every ``chunk_len`` steps and execute the chunk open loop.
`StateBCPolicy` reads the simulator's privileged state, so it is bound to the environment
(``bind``) as the scripted expert is; `PixelBCPolicy` sees only the frames and the instruction.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch

from cowvla.benchmarks import Observation, TaskSpec
from cowvla.evaluation.policies import ReadsEnvironment
from cowvla.models.reference import PixelBC, StateBC
from cowvla.models.reference.instruction import pad_text
from cowvla.data.frames import to_tensor


class _ChunkQueue:
    """Predict a chunk whenever the queue is empty; hand out one step at a time."""

    def __init__(self, model: torch.nn.Module, text: Callable[[str], list[int]]):
        self.model, self.text = model.eval(), text
        self.device = next(model.parameters()).device
        self._queue = np.zeros((0, 0, 0), dtype=np.float32)

    def _start(self, tasks: Sequence[TaskSpec]) -> None:
        self._text_ids = pad_text([self.text(t.instruction) for t in tasks]).to(self.device)
        self._queue = np.zeros((len(tasks), 0, self.model.config.action_dim), dtype=np.float32)

    @property
    def _needs_chunk(self) -> bool:
        return self._queue.shape[1] == 0

    @torch.no_grad()
    def _predict(self, inputs: torch.Tensor) -> None:
        self._queue = self.model(inputs.to(self.device), self._text_ids).clamp(-1, 1).float().cpu().numpy()

    def _pop(self) -> np.ndarray:
        action, self._queue = self._queue[:, 0], self._queue[:, 1:]
        return action


class StateBCPolicy(ReadsEnvironment, _ChunkQueue):
    """`StateBC` on the bound environment's privileged state (privileged, like the expert)."""

    def __init__(self, model: StateBC, text: Callable[[str], list[int]]):
        _ChunkQueue.__init__(self, model, text)

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        ReadsEnvironment.reset(self, tasks)
        self._start(tasks)

    def act(self, obs: Observation) -> np.ndarray:
        if self._needs_chunk:
            self._predict(torch.from_numpy(self._env.privileged_state()))
        return self._pop()


class PixelBCPolicy(_ChunkQueue):
    """`PixelBC` on the observed frames."""

    def __init__(self, model: PixelBC, text: Callable[[str], list[int]]):
        super().__init__(model, text)

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self._start(tasks)

    def act(self, obs: Observation) -> np.ndarray:
        if self._needs_chunk:
            self._predict(to_tensor(obs.image))
        return self._pop()
