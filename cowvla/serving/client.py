"""`PolicyClient`: a policy behind ``cowvla serve``, in the evaluator's `Policy` contract.

The evaluator drives it like a local policy (``reset`` per batch of episodes, ``act`` every step):
it asks the server for a chunk whenever the last one is spent and executes it open loop, as the
local chunked policies do, so with greedy decoding it returns the same actions. Any other
program drives it with ``start`` and ``decide``:

    with PolicyClient("ws://127.0.0.1:8000") as policy:
        policy.start(["put the red block in the green bowl"])      # one instruction per episode
        chunk = policy.decide(images)   # images (B, V, H, W, 3) uint8 -> actions (B, n, action_dim)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import ExitStack

import numpy as np
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.sync.client import connect

from cowvla.benchmarks import Observation, TaskSpec
from cowvla.errors import UserError
from cowvla.evaluation.policies import OpenLoopChunks
from cowvla.serving.protocol import ProtocolError, pack, unpack


class ServerError(UserError):
    """The policy server could not be reached, refused a request (its one-line reply), or went away."""


class PolicyClient(OpenLoopChunks):
    """Connect to the policy server at ``url`` and read its metadata (`metadata`).

    Parameters:
        url: ``ws://HOST:PORT`` of a ``cowvla serve``.
        frames: observation -> ``(B, V, H, W, 3)`` camera views (the benchmark's `Benchmark.frames`);
            None: the observation's one image.
        views: the names of the views ``frames`` gives, in order; the served policy's views are
            picked from them by name. None: ``frames`` gives exactly the served views.
        timeout: seconds to wait for the connection and for each reply.
    """

    def __init__(self, url: str, frames: Callable[[Observation], np.ndarray] | None = None,
                 views: Sequence[str] | None = None, timeout: float = 300.0):
        self.url, self.timeout = url, timeout
        self._open = ExitStack()  # connect() is a context manager; the connection outlives this call
        try:
            self._connection = self._open.enter_context(connect(url, compression=None, open_timeout=timeout))
            self.metadata = unpack(self._connection.recv(timeout))
        except (OSError, InvalidURI, InvalidHandshake, ConnectionClosed, ProtocolError) as exc:
            raise ServerError(f"{url}: cannot reach a policy server ({type(exc).__name__}: {exc}); "
                              "start one with `cowvla serve checkpoint=DIR`") from None
        self._frames = frames if frames is not None else (lambda obs: obs.image[:, None])
        served = list(self.metadata["views"])
        missing = [v for v in served if views is not None and v not in views]
        if missing:
            self.close()
            raise ServerError(f"{url}: the served {self.metadata['policy']} sees views {served}; "
                              f"this side gives {list(views)}")
        self._pick = None if views is None else [list(views).index(v) for v in served]
        self._env = None
        self.steps = 0  # the server's step count of the current episodes

    def bind(self, env) -> None:
        """The environment whose privileged state goes with each observation, for a served policy
        that reads it (``metadata["state_dim"]`` set); other policies never see it."""
        self._env = env

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self.start([t.instruction for t in tasks])
        self.clear_chunk()

    def act_chunk(self, obs: Observation) -> np.ndarray:
        images = None
        if self.metadata["views"]:
            frames = self._frames(obs)
            images = frames if self._pick is None else frames[:, self._pick]
        state = None
        if self.metadata["state_dim"] is not None:
            if self._env is None:
                raise ServerError(f"{self.url}: the served {self.metadata['policy']} reads the simulator's state; "
                                  "bind(env) first (the evaluator does) or pass state to decide()")
            state = self._env.privileged_state()
        return self.decide(images, state)

    def start(self, instructions: Sequence[str]) -> None:
        """Start one episode per instruction (the server's policy is reset)."""
        self._request({"type": "reset", "instructions": list(instructions)})
        self.steps = 0

    def decide(self, images: np.ndarray | None = None, state: np.ndarray | None = None) -> np.ndarray:
        """``(B, n, action_dim)`` float32: the next n actions of every episode, decided on
        ``images`` (``(B, V, H, W, 3)`` uint8, the served views) and ``state`` (``(B, D)``, if it reads one)."""
        message = {"type": "act"}
        if images is not None:
            message["images"] = np.asarray(images)
        if state is not None:
            message["state"] = np.asarray(state)
        reply = self._request(message)
        self.steps = int(reply["steps"])
        return reply["actions"]

    def _request(self, message: dict) -> dict:
        try:
            self._connection.send(pack(message))
            reply = unpack(self._connection.recv(self.timeout))
        except (ConnectionClosed, TimeoutError, ProtocolError) as exc:
            raise ServerError(f"{self.url}: no reply from the policy server ({type(exc).__name__}: {exc})") from None
        if reply["type"] == "error":
            raise ServerError(f"{self.url}: the server answered: {reply['message']}")
        return reply

    def close(self) -> None:
        self._open.close()

    def __enter__(self) -> "PolicyClient":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
