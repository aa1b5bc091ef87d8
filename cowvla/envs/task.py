"""A benchmark task as policies, datasets and environments see it (every benchmark makes them).

It lives below the benchmarks (`cowvla.benchmarks` re-exports it) because the built-in
environments define their tasks with it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TaskSpec:
    """A benchmark task as policies and datasets see it.

    Parameters:
        suite: the suite name (``spatial``/``object``/``goal``/``long``, or a benchmark's own).
        index: position in its suite.
        name: short stable snake-case name.
        instruction: the canonical instruction.
        paraphrases: alternative wordings of the instruction (may be empty).
        max_steps: step limit of an episode.
        global_index: unique across the benchmark's tasks (the dataset's task id).
    """

    suite: str
    index: int
    name: str
    instruction: str
    paraphrases: tuple[str, ...]
    max_steps: int
    global_index: int
