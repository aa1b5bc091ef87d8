"""Benchmarks behind one contract (`cowvla.benchmarks.base.Benchmark`), chosen by ``benchmark.kind``.

    bench = get_benchmark(cfg.benchmark)     # tabletop | libero | metaworld
    env = bench.make_env(bench.tasks(["goal"]), image_size=64)

Each benchmark's module is imported on first use, so a benchmark whose simulator is an optional
extra (LIBERO, Meta-World) costs nothing until it is asked for.
"""

from __future__ import annotations

import importlib
from typing import Any

from cowvla.benchmarks.base import Benchmark, Observation, TaskSpec, TrainingData, VecEnv
from cowvla.errors import UserError

# benchmark.kind -> "module:class"
BENCHMARKS = {"tabletop": "cowvla.benchmarks.tabletop:TabletopBenchmark",
              "libero": "cowvla.benchmarks.libero:LiberoBenchmark",
              "metaworld": "cowvla.benchmarks.metaworld:MetaWorldBenchmark"}


def benchmark_class(kind: str) -> type[Benchmark]:
    """The class registered for ``benchmark.kind``."""
    if kind not in BENCHMARKS:
        raise UserError(f"benchmark.kind={kind}: expected one of {', '.join(BENCHMARKS)}")
    module, name = BENCHMARKS[kind].split(":")
    return getattr(importlib.import_module(module), name)


def get_benchmark(cfg: Any) -> Benchmark:
    """The benchmark a ``benchmark`` config node describes."""
    return benchmark_class(cfg.kind).from_config(cfg)


__all__ = ["BENCHMARKS", "Benchmark", "benchmark_class", "Observation", "TaskSpec", "TrainingData", "VecEnv", "get_benchmark"]
