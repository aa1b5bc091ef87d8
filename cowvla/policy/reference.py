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
from cowvla.envs.privileged import ReadsEnvironment
from cowvla.evaluation.policies import OpenLoopChunks
from cowvla.models.reference import PixelBC, StateBC
from cowvla.models.reference.instruction import pad_text
from cowvla.data.frames import to_tensor


class _ChunkBCPolicy(OpenLoopChunks):
    """A chunk-predicting reference model and the instruction ids of the current episodes."""

    def __init__(self, model: torch.nn.Module, text: Callable[[str], list[int]]):
        self.model, self.text = model.eval(), text
        self.device = next(model.parameters()).device

    def _start(self, tasks: Sequence[TaskSpec]) -> None:
        self._text_ids = pad_text([self.text(t.instruction) for t in tasks]).to(self.device)
        self.clear_chunk()

    @torch.no_grad()
    def _predict(self, inputs: torch.Tensor) -> np.ndarray:
        return self.model(inputs.to(self.device), self._text_ids).clamp(-1, 1).float().cpu().numpy()


class StateBCPolicy(ReadsEnvironment, _ChunkBCPolicy):
    """`StateBC` on the bound environment's privileged state (privileged, like the expert)."""

    def __init__(self, model: StateBC, text: Callable[[str], list[int]]):
        _ChunkBCPolicy.__init__(self, model, text)

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        ReadsEnvironment.reset(self, tasks)
        self._start(tasks)

    def act_chunk(self, obs: Observation) -> np.ndarray:
        return self._predict(torch.from_numpy(self._env.privileged_state()))


class PixelBCPolicy(_ChunkBCPolicy):
    """`PixelBC` on the observed frames."""

    def __init__(self, model: PixelBC, text: Callable[[str], list[int]]):
        super().__init__(model, text)

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self._start(tasks)

    def act_chunk(self, obs: Observation) -> np.ndarray:
        return self._predict(to_tensor(obs.image))
