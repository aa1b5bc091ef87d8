"""The policy contract of the evaluator, and the reference policies.

LeRobot-style: ``reset(tasks)`` at the start of a batch of episodes, then ``act(obs)`` every
step, returning ``(B, action_dim)`` actions. A chunked policy (`ChunkPolicy`) also says what it
decides at once, ``act_chunk(obs)``: the next n actions of every environment, which
`OpenLoopChunks` hands out one step at a time (in process, and behind ``cowvla serve``).
Tasks and observations are the benchmark contract's (`cowvla.benchmarks`).
A policy that reads the simulator's true state (the scripted expert) additionally has
``bind(env)``: the evaluator hands it the environment before ``reset``. Learned policies never
get that channel, so they cannot peek by accident.
"""

from __future__ import annotations

import copy
from collections import defaultdict
from typing import TYPE_CHECKING, Any, Callable, Protocol, Sequence, runtime_checkable

import numpy as np

from cowvla.benchmarks import Observation, TaskSpec
from cowvla.data.episode import Episode
from cowvla.envs.privileged import ReadsEnvironment
from cowvla.envs.tabletop import ACTION_DIM, ScriptedExpert, TabletopVecEnv
from cowvla.envs.tabletop.collect import STOP_ACTION

if TYPE_CHECKING:
    from cowvla.tokenizers.fast import FastTokenizer


@runtime_checkable
class Policy(Protocol):
    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        """Start new episodes, one per task (the batch's environments, in order)."""

    def act(self, obs: Observation) -> np.ndarray:
        """``(B, action_dim)`` actions in [-1, 1] for the current observations."""


@runtime_checkable
class ChunkPolicy(Policy, Protocol):
    def act_chunk(self, obs: Observation) -> np.ndarray:
        """``(B, n, action_dim)`` actions in [-1, 1] for the next n steps, decided on ``obs``."""


class OpenLoopChunks:
    """`Policy.act` of a `ChunkPolicy`: decide a chunk whenever the last one is spent, then hand
    it out one step at a time, open loop (the observations in between are not looked at)."""

    _chunk: np.ndarray | None = None

    def clear_chunk(self) -> None:
        """Drop what is left of the current chunk (every ``reset`` does)."""
        self._chunk = None

    def act(self, obs: Observation) -> np.ndarray:
        if self._chunk is None or self._chunk.shape[1] == 0:
            self._chunk = self.act_chunk(obs)
        action, self._chunk = self._chunk[:, 0], self._chunk[:, 1:]
        return action


@runtime_checkable
class PrivilegedPolicy(Policy, Protocol):
    def bind(self, env: TabletopVecEnv) -> None:
        """Receive the environment (reset already) whose true state the policy may read."""


class ExpertChunkPolicy(ReadsEnvironment):
    """The noise-free expert seen through a learned policy's action interface (privileged).

    Every ``chunk_len`` steps it plans the next chunk by running the expert on a copy of the
    environment, sends the chunk through the FAST tokenizer and back (when given one), and
    executes it open loop, as the VLA policy executes its decoded chunks. Its success is the
    ceiling that chunking and tokenization leave a learned policy: where it is near the
    expert's, a learned policy's failures lie in what it perceives and decides, not in the
    action tokens it has to emit.

    Parameters:
        fast: the tokenizer the learned policy decodes with; None executes the raw chunks.
        chunk_len: steps per chunk (the decoder's l_a).
        seed: the expert's seed, as for `ScriptedExpert`.
        lookahead: ``(env, chunk_len) -> (B, chunk_len, A)``, another benchmark's expert planning
            from the environment's state (`Benchmark.expert_lookahead`); None: the tabletop's
            expert on a copy of the environment.
    """

    def __init__(self, fast: "FastTokenizer | None" = None, chunk_len: int = 10, seed: int = 0,
                 lookahead: "Callable[[Any, int], np.ndarray] | None" = None):
        if chunk_len < 1:
            raise ValueError(f"chunk_len {chunk_len} must be >= 1")
        if fast is not None and fast.chunk_length != chunk_len:
            raise ValueError(f"the FAST tokenizer encodes chunks of {fast.chunk_length} steps; chunk_len is {chunk_len}")
        self._fast, self._chunk_len = fast, chunk_len
        self._expert = ScriptedExpert(seed, noise=0.0)
        self._lookahead = lookahead or self._tabletop_lookahead

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        super().reset(tasks)
        self._t = 0

    def act(self, obs: Observation) -> np.ndarray:
        if self._t % self._chunk_len == 0:
            self._chunk = self._plan_chunk()
        action = self._chunk[:, self._t % self._chunk_len]
        self._t += 1
        return action

    def _tabletop_lookahead(self, env: TabletopVecEnv, chunk_len: int) -> np.ndarray:
        """``(B, chunk_len, ACTION_DIM)``: the tabletop expert's next steps, run on a copy of ``env``."""
        lookahead = copy.deepcopy(env)
        steps = []
        for _ in range(chunk_len):
            label, _ = self._expert.act(lookahead)  # noise-free: executed == label
            lookahead.step(label)
            steps.append(label)
        return np.stack(steps, axis=1)

    def _plan_chunk(self) -> np.ndarray:
        """``(B, chunk_len, A)``: the expert's next steps from the current state, through the interface."""
        chunk = self._lookahead(self._env, self._chunk_len)
        if self._fast is not None:
            chunk = self._fast.decode(self._fast.encode(chunk), strict=True)
        return np.clip(chunk, -1.0, 1.0).astype(np.float32)


class RandomPolicy:
    """Uniform random actions in [-1, 1] (the floor of every table).

    Parameters:
        seed: seeds the action stream.
        action_dim: the benchmark's action size.
    """

    def __init__(self, seed: int = 0, action_dim: int = ACTION_DIM):
        self._rng = np.random.default_rng(seed)
        self._n, self._dim = 0, action_dim

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self._n = len(tasks)

    def act(self, obs: Observation) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, (self._n, self._dim)).astype(np.float32)


class ReplayPolicy:
    """Replays, open loop, a recorded demo of the same task (recorded from another initial state).

    What a policy that ignores the camera could at best do; demos come from training seeds,
    which never coincide with evaluation seeds. Demos of a task are used in turn; past a
    demo's end the arm stops with the gripper open.

    Parameters:
        episodes: action-labelled episodes; every evaluated task needs at least one.
        idle_action: what to send past a demo's end (the benchmark's `idle_action`).
    """

    def __init__(self, episodes: Sequence[Episode], idle_action: np.ndarray = STOP_ACTION):
        self._idle = np.asarray(idle_action, dtype=np.float32)
        self._demos: dict[int, list[np.ndarray]] = defaultdict(list)
        for e in episodes:
            if e.actions is None:
                raise ValueError(f"episode of task {e.task_name!r} has no actions; ReplayPolicy needs action-labelled demos")
            self._demos[e.task_index].append(e.actions)
        self._next: dict[int, int] = defaultdict(int)
        self._plans: list[np.ndarray] = []

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self._plans = []
        for task in tasks:
            demos = self._demos.get(task.global_index)
            if not demos:
                raise ValueError(f"no demo of task {task.suite}/{task.name} to replay; expected at least one episode of it")
            self._plans.append(demos[self._next[task.global_index] % len(demos)])
            self._next[task.global_index] += 1

    def act(self, obs: Observation) -> np.ndarray:
        return np.stack([plan[t] if t < len(plan) else self._idle for plan, t in zip(self._plans, obs.step.tolist())])
