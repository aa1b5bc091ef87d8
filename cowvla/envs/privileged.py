"""Policies that read the simulator's true state: the environment `bind` hands them.

The evaluator binds such a policy to the environment before ``reset``; learned policies never get
that channel, so they cannot peek by accident. It lives with the environments, below the
benchmarks, because each benchmark ships its own scripted expert on top of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class ReadsEnvironment:
    """What the privileged policies share: the environment `bind` hands them, and a `reset`
    that refuses tasks other than the ones that environment runs."""

    _env: Any = None

    def bind(self, env: Any) -> None:
        self._env = env

    def reset(self, tasks: Sequence[Any]) -> None:
        if self._env is None or tuple(tasks) != self._env.tasks:
            raise RuntimeError(f"{type(self).__name__} must be bound to the environment running these tasks; "
                               "call bind(env) first")
