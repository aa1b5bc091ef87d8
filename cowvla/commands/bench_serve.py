"""``cowvla bench serve``: a served policy's decisions/s and latency over loopback, beside the same
policy in process, in one run.

    cowvla bench serve [checkpoint=DIR] [--clients 1,8] [--decisions N] [--warmup W] [OVERRIDES]

``checkpoint=DIR`` is any servable artifact (`cowvla.serving.loading.SERVABLE`); without it the configured
variant's finetune chain is built or reused. One decision is one chunk for one episode (one
robot), on the first evaluation task's first initial state as the benchmark renders it.

- in process: the policy session the server runs (`PolicySession`), without the wire, W warm-up
  then N timed decisions;
- served: a ``cowvla serve`` child process on a free loopback port; for each client count c,
  c `PolicyClient` threads of this process, each W warm-up then N timed decisions, the timed
  ones of all clients overlapping. The server decides one request at a time, so c clients share
  its decisions/s and wait for each other.

Per row: decisions/s (all clients together), p50 and p99 of one decision's latency (ms), and
the served decisions/s ÷ the in-process ones.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import torch

from cowvla.benchmarks import get_benchmark
from cowvla.commands.evaluate import expand_shorthands
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.serving import PolicyClient, ServedPolicy
from cowvla.serving.loading import load_served_policy
from cowvla.serving.process import ServeProcess
from cowvla.serving.served import PolicySession
from cowvla.stages.base import plain
from cowvla.stages.pipeline import run_pipeline
from cowvla.training.loop import pick_device

FLAGS = {"--clients": "client counts, comma-separated integers >= 1", "--decisions": "timed decisions per client, an integer >= 1",
         "--warmup": "warm-up decisions per client, an integer >= 0"}


def parse(args: list[str]) -> tuple[dict, list[str]]:
    """``(options, overrides)`` from the command line; UserError naming the flag on bad input."""
    opts: dict = {"clients": [1, 8], "decisions": 50, "warmup": 5}
    overrides, i = [], 0
    while i < len(args):
        arg = args[i]
        if arg not in FLAGS:
            overrides.append(arg)
            i += 1
            continue
        value = args[i + 1] if i + 1 < len(args) else ""
        items = value.split(",") if arg == "--clients" else [value]
        low = 0 if arg == "--warmup" else 1
        if not all(v.isdigit() and int(v) >= low for v in items):
            raise UserError(f"bench serve {arg}={value}: expected {FLAGS[arg]}")
        opts[arg[2:]] = [int(v) for v in items] if arg == "--clients" else int(value)
        i += 2
    return opts, expand_shorthands(overrides)


def _observation(cfg, served: ServedPolicy) -> dict:
    """The ``act`` request of the first evaluation task's first initial state, and its instruction."""
    benchmark = get_benchmark(cfg.benchmark)
    task = benchmark.tasks(list(cfg.eval.suites), plain(cfg.benchmark.task_indices))[0]
    env = benchmark.make_env([task], served.image_size or cfg.benchmark.image_size)
    obs = env.reset(benchmark.initial_states(task, 1))
    request = {"type": "act"}
    if served.views:
        request["images"] = benchmark.frames(obs)[:, [list(benchmark.views).index(v) for v in served.views]]
    if served.state_dim is not None:
        request["state"] = env.privileged_state()
    env.close()
    return {"instruction": task.instruction, "request": request}


def _row(latencies: list[float], seconds: float) -> dict:
    return {"decisions_per_s": len(latencies) / seconds, "p50_ms": 1000 * float(np.percentile(latencies, 50)),
            "p99_ms": 1000 * float(np.percentile(latencies, 99)), "decisions": len(latencies)}


def in_process(served: ServedPolicy, observation: dict, warmup: int, decisions: int) -> dict:
    session = PolicySession(served)
    session.handle({"type": "reset", "instructions": [observation["instruction"]]})
    latencies = []
    for _ in range(warmup + decisions):
        start = time.perf_counter()
        session.handle(observation["request"])
        latencies.append(time.perf_counter() - start)
    return _row(latencies[warmup:], sum(latencies[warmup:]))


def over_loopback(url: str, clients: int, observation: dict, warmup: int, decisions: int) -> dict:
    """``clients`` clients at once, each its own connection and episode."""
    request = observation["request"]
    ready = threading.Barrier(clients + 1, timeout=600)

    def client() -> list[float]:
        with PolicyClient(url) as policy:
            try:
                policy.start([observation["instruction"]])
                for _ in range(warmup):
                    policy.decide(request.get("images"), request.get("state"))
            except BaseException:
                ready.abort()  # the others stop waiting for this client
                raise
            ready.wait()
            latencies = []
            for _ in range(decisions):
                start = time.perf_counter()
                policy.decide(request.get("images"), request.get("state"))
                latencies.append(time.perf_counter() - start)
            return latencies

    with ThreadPoolExecutor(clients) as pool:
        futures = [pool.submit(client) for _ in range(clients)]
        try:
            ready.wait()
        except threading.BrokenBarrierError:
            pass  # a client failed: its result below raises why
        start = time.perf_counter()
        latencies = [t for f in futures for t in f.result()]
        seconds = time.perf_counter() - start
    return _row(latencies, seconds)


def bench_serve_command(args: list[str]) -> dict:
    opts, overrides = parse(args)
    cfg = compose(overrides)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    checkpoint = cfg.eval.checkpoint
    if checkpoint is None:
        checkpoint = str(run_pipeline(cfg, target="finetune")["finetune"].artifact.path)
    served = load_served_policy(checkpoint, pick_device(cfg.device), cfg.eval.temperature, cfg.seed)
    observation = _observation(cfg, served)
    local = in_process(served, observation, opts["warmup"], opts["decisions"])
    rows = {}
    with ServeProcess([f"checkpoint={checkpoint}", *[o for o in overrides if not o.startswith("eval.checkpoint=")]]) as server:
        for clients in opts["clients"]:
            row = over_loopback(server.url, clients, observation, opts["warmup"], opts["decisions"])
            rows[f"clients={clients}"] = {**row, "vs_in_process": row["decisions_per_s"] / local["decisions_per_s"]}
    return {"checkpoint": checkpoint, "policy": served.kind, "artifact_key": served.artifact_key,
            "device": str(pick_device(cfg.device)), "torch_threads": torch.get_num_threads(),
            "views": list(served.views), "image_size": served.image_size, "chunk_len": served.chunk_len,
            "in_process": local, "served": rows}
