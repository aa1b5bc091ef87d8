"""What ``cowvla serve`` serves: a loaded policy (`ServedPolicy`), a fresh instance of it per client
(`PolicySession`), and the checks every request passes before the policy sees it.

The weights are loaded once (`cowvla.serving.loading`); each client's policy instance shares
them and keeps its own episodes, keyframe window and sampling generator, so a client sees
exactly what a fresh in-process policy would.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cowvla.benchmarks import TaskSpec
from cowvla.evaluation.policies import ChunkPolicy, PrivilegedPolicy
from cowvla.serving.protocol import ProtocolError
from cowvla.tracking.provenance import code_version


@dataclass
class ServedObservation:
    """A client's observation as the served policy reads it.

    Parameters:
        views: ``(B, V, H, W, 3)`` uint8 camera views in the policy's view order (V may be 0).
        state: ``(B, D)`` float32 state, for a policy that reads one; else None.
        step: ``(B,)`` the policy's step count in the episode before this decision.
    """

    views: np.ndarray
    state: np.ndarray | None
    step: np.ndarray

    @property
    def image(self) -> np.ndarray:
        """``(B, H, W, 3)``: the first view, the one a single-view policy reads."""
        return self.views[:, 0]


def served_views(obs: ServedObservation) -> np.ndarray:
    """``(B, V, H, W, 3)``: the camera views of a served observation (a served VLA policy's ``frames``)."""
    return obs.views


class _ClientState:
    """What a privileged policy reads on the server: the tasks of the client's episodes and the
    state the client sent with its latest observation (read from its own environment)."""

    def __init__(self, tasks: tuple[TaskSpec, ...]):
        self.tasks, self.state = tasks, None

    def privileged_state(self) -> np.ndarray:
        return self.state


@dataclass(frozen=True)
class ServedPolicy:
    """A loaded policy and what its clients must send.

    Parameters:
        new_policy: a fresh `ChunkPolicy` over the loaded weights (one per client).
        kind: the artifact's stage (``finetune``, ``pixel_bc``, ``state_bc``).
        artifact_key: the artifact's key.
        views: the camera views every observation carries, in order (empty: none).
        image_size: their square size in pixels (None without views).
        state_dim: the size of the state every observation carries (None: no state).
        action_dim, chunk_len: of the chunks it returns.
        temperature, seed: of its decoding (0: greedy).
    """

    new_policy: Callable[[], ChunkPolicy]
    kind: str
    artifact_key: str
    views: tuple[str, ...]
    image_size: int | None
    state_dim: int | None
    action_dim: int
    chunk_len: int
    temperature: float
    seed: int

    def metadata(self) -> dict:
        """The message a client gets on connecting."""
        return {"type": "metadata", "policy": self.kind, "artifact_key": self.artifact_key, "code_version": code_version(),
                "views": list(self.views), "image_size": self.image_size, "state_dim": self.state_dim,
                "action_dim": self.action_dim, "chunk_len": self.chunk_len, "temperature": self.temperature,
                "seed": self.seed}

    def observation(self, request: dict, episodes: int, step: int) -> ServedObservation:
        """The checked observation of an ``act`` request for ``episodes`` episodes; `ProtocolError` naming what was expected."""
        views = np.zeros((episodes, 0, 0, 0, 3), dtype=np.uint8)
        if self.views:
            size = self.image_size
            views = _checked(request, "images", np.uint8, (episodes, len(self.views), size, size, 3),
                             f"{episodes} episode(s) x {len(self.views)} view(s) ({', '.join(self.views)}) of {size}x{size} pixels")
        state = None
        if self.state_dim is not None:
            state = _checked(request, "state", None, (episodes, self.state_dim),
                             f"{episodes} episode(s) x {self.state_dim} state values").astype(np.float32, copy=False)
        return ServedObservation(views, state, np.full(episodes, step))


def _checked(request: dict, key: str, dtype, shape: tuple[int, ...], meaning: str) -> np.ndarray:
    value = request.get(key)
    ok_dtype = isinstance(value, np.ndarray) and (value.dtype == dtype if dtype is not None else value.dtype.kind in "iuf")
    if not ok_dtype or value.shape != shape:
        got = f"{value.dtype} {tuple(value.shape)}" if isinstance(value, np.ndarray) else type(value).__name__
        wanted = f"{np.dtype(dtype) if dtype is not None else 'float'} {shape}"
        raise ProtocolError(f"act: '{key}' is {got}; expected {wanted}: {meaning}")
    return value


class PolicySession:
    """One client's policy instance and its episodes; `handle` answers one request."""

    def __init__(self, served: ServedPolicy):
        self.served, self.policy = served, served.new_policy()
        self.episodes, self.steps = 0, 0
        self._client: _ClientState | None = None

    def handle(self, request: dict) -> dict:
        if request["type"] == "reset":
            return self._reset(request.get("instructions"))
        if request["type"] == "act":
            return self._act(request)
        raise ProtocolError(f"unknown message type {request['type']!r}; expected reset or act")

    def _reset(self, instructions) -> dict:
        if not isinstance(instructions, list) or not instructions or not all(isinstance(i, str) for i in instructions):
            raise ProtocolError("reset: expected 'instructions', a non-empty list of strings (one per episode)")
        # Served policies read only a task's instruction; the rest names the client's episode.
        tasks = tuple(TaskSpec("served", i, f"episode_{i}", text, (), 0, i) for i, text in enumerate(instructions))
        if isinstance(self.policy, PrivilegedPolicy):
            self._client = _ClientState(tasks)
            self.policy.bind(self._client)
        self.policy.reset(tasks)
        self.episodes, self.steps = len(tasks), 0
        return {"type": "reset", "episodes": self.episodes}

    def _act(self, request: dict) -> dict:
        if not self.episodes:
            raise ProtocolError("act before reset: send a reset with one instruction per episode first")
        obs = self.served.observation(request, self.episodes, self.steps)
        if self._client is not None:
            self._client.state = obs.state
        chunk = np.asarray(self.policy.act_chunk(obs), dtype=np.float32)
        self.steps += chunk.shape[1]
        return {"type": "actions", "actions": chunk, "steps": self.steps}
