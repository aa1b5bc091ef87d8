"""Build several pipelines' stages side by side, each in its own process with a share of the cores.

``run_concurrently(jobs)`` takes ``(cfg, target)`` pairs (the main job and its baselines, say),
merges their stage graphs (a node two jobs share is built once) and runs every node whose
inputs are ready in a child process, ``threads`` split between the children. A child runs
the serial pipeline up to its node, so everything upstream is reused and the node is built
exactly as ``run_pipeline`` would build it; a cache that feeds the next node's random stream
(``Stage.feeds_next``) is built in the same child as that node, so the seeds are the serial ones.

Each child writes its progress bars on a terminal line of its own (tqdm's ``position``). A
child that fails stops the others (their locks and work folders are released as on Ctrl-C:
nothing half-written becomes an artifact), and its error is raised here as it was there.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from cowvla.errors import NonFiniteLossError, StorageError, UserError
from cowvla.stages.graph import StageOutcome, plan_keys, store_for
from cowvla.stages.registry import STAGES

# Errors a child reports by name, re-raised here so the CLI prints them as it would serially.
REPORTED = {cls.__name__: cls for cls in (UserError, NonFiniteLossError, StorageError)}
POLL_SECONDS = 0.2


def core_budget(cfg: DictConfig) -> int:
    """The threads the children share: ``threads``, or every core this process may use."""
    return cfg.threads if cfg.threads > 0 else len(os.sched_getaffinity(0))


def split_threads(total: int, n: int) -> list[int]:
    """``total`` threads over ``n`` processes, as evenly as possible, never 0 threads to any."""
    if n < 1:
        raise ValueError(f"split_threads: n={n}, expected at least 1")
    base, extra = divmod(max(total, n), n)
    return [base + (i < extra) for i in range(n)]


@dataclass
class Task:
    """One child's work: build ``node`` (and ``absorbed``, the caches it goes on from) for ``cfg``."""

    ident: tuple[str, str]  # (stage name, artifact key): what a finished task leaves in the store
    node: str
    cfg: DictConfig
    absorbed: list[tuple[str, tuple[str, str]]] = field(default_factory=list)  # (node, ident) built first
    needs: set[tuple[str, str]] = field(default_factory=set)  # idents that must exist before it starts


def plan_tasks(jobs: list[tuple[DictConfig, str]]) -> tuple[list[Task], list[dict[str, tuple[str, str]]]]:
    """The merged graph: tasks in a valid start order, and each job's node -> ident."""
    tasks: dict[tuple[str, str], Task] = {}
    provider: dict[tuple[str, str], tuple[str, str]] = {}  # ident -> the task that builds it
    job_idents: list[dict[str, tuple[str, str]]] = []
    for cfg, target in jobs:
        keys = plan_keys(cfg, target)
        idents = {node: (STAGES[node].name, key) for node, key in keys.items()}
        job_idents.append(idents)
        nodes = list(keys)
        pending: list[tuple[str, tuple[str, str]]] = []  # feeds_next caches waiting for their consumer
        for i, node in enumerate(nodes):
            ident = idents[node]
            stage = STAGES[node]
            if ident in provider:  # an earlier job builds it (and so the caches it goes on from)
                for _, absorbed_ident in pending:
                    provider[absorbed_ident] = provider[ident]
                pending = []
                continue
            deps = {idents[d] for d in stage.inputs(cfg) if d in idents}
            if stage.feeds_next and i + 1 < len(nodes):
                pending.append((node, ident))
                provider[ident] = None  # filled in by the consumer below
                continue
            task = Task(ident, node, cfg, absorbed=pending)
            for absorbed_node, absorbed_ident in pending:
                provider[absorbed_ident] = ident
                deps |= {idents[d] for d in STAGES[absorbed_node].inputs(cfg) if d in idents}
            task.needs = deps - {a for _, a in pending}
            provider[ident] = ident
            tasks[ident] = task
            pending = []
    for task in tasks.values():
        task.needs = {provider[need] for need in task.needs}
    return list(tasks.values()), job_idents


def run_concurrently(jobs: list[tuple[DictConfig, str]], log=print) -> list[dict]:
    """Build every job's stages; return each job's node -> StageOutcome, as ``run_pipeline`` does."""
    tasks, job_idents = plan_tasks(jobs)
    store = store_for(jobs[0][0])
    budget = core_budget(jobs[0][0])
    finished: dict[tuple[str, str], tuple[bool, float]] = {}  # ident -> (reused, seconds)
    todo = []
    for task in tasks:
        if _reusable(store, task):
            finished[task.ident] = (True, 0.0)
            log(f"[reused] {task.node:<16} {task.ident[1]}  {0.0:7.1f}s  {store.path(*task.ident)}")
        else:
            todo.append(task)
    running: dict[tuple[str, str], _Child] = {}
    with tempfile.TemporaryDirectory(prefix="cowvla-stages-") as scratch:
        try:
            while todo or running:
                ready = [t for t in todo if t.needs <= finished.keys()]
                free = budget - sum(child.threads for child in running.values())
                launch = ready[:min(len(ready), free)]
                if not launch and not running:
                    raise RuntimeError(f"stage graph stuck: {[t.node for t in todo]} wait on inputs nobody builds")
                for task, threads in zip(launch, split_threads(free, len(launch)) if launch else []):
                    todo.remove(task)
                    lines = {child.position for child in running.values()}
                    position = min(set(range(len(lines) + 1)) - lines)
                    running[task.ident] = _Child.start(task, threads, position, Path(scratch))
                    log(f"[start ] {task.node:<16} {task.ident[1]}  {threads} thread(s)")
                for ident, child in list(running.items()):
                    if child.process.poll() is None:
                        continue
                    del running[ident]
                    for node, (reused, seconds, key) in child.outcomes().items():
                        finished[child.ident_of(node)] = (reused, seconds)
                        log(f"[{'reused' if reused else 'ran   '}] {node:<16} {key}  {seconds:7.1f}s  "
                            f"{store.path(STAGES[node].name, key)}")
                    sys.stdout.flush()
                if running:
                    time.sleep(POLL_SECONDS)
        finally:
            for child in running.values():
                child.stop()
    results = []
    for idents in job_idents:
        outcomes = {}
        for node, ident in idents.items():
            artifact = store.get(*ident)
            if artifact is None:
                continue  # a cache whose consumer was reused: nothing needed it
            reused, seconds = finished.get(ident, (True, 0.0))
            outcomes[node] = StageOutcome(node, ident[1], reused, seconds, artifact)
        results.append(outcomes)
    return results


def _reusable(store, task: Task) -> bool:
    """Whether the task's artifact exists intact and nobody asked to rebuild it or a cache it goes
    on from (checked in a child otherwise, where the store's damage policy applies)."""
    cfg = task.cfg
    force = set(cfg.stages.force)
    if any(node in force or ident[0] in force for node, ident in [(task.node, task.ident), *task.absorbed]):
        return False
    artifact = store.get(*task.ident)
    return artifact is not None and not artifact.problems(full=cfg.artifacts.verify == "full")


@dataclass
class _Child:
    task: Task
    threads: int
    position: int  # its progress bars' terminal line
    process: subprocess.Popen
    result: Path

    @classmethod
    def start(cls, task: Task, threads: int, position: int, scratch: Path) -> _Child:
        stem = f"{task.node.replace('/', '-')}-{task.ident[1]}"
        config, result = scratch / f"{stem}.yaml", scratch / f"{stem}.json"
        built = [node for node, _ in task.absorbed] + [task.node]
        force = [n for n in task.cfg.stages.force if n in built or n in {STAGES[b].name for b in built}]
        cfg = OmegaConf.merge(task.cfg, {"threads": threads, "stages": {"force": force},
                                         "perf": {"concurrent_stages": False}})
        config.write_text(OmegaConf.to_yaml(cfg, resolve=True))
        env = {**os.environ, "TQDM_POSITION": str(position), "OMP_NUM_THREADS": str(threads)}
        process = subprocess.Popen([sys.executable, "-m", "cowvla.stages.child", str(config), str(result),
                                    *built], env=env)
        return cls(task, threads, position, process, result)

    def ident_of(self, node: str) -> tuple[str, str]:
        return self.task.ident if node == self.task.node else dict(self.task.absorbed)[node]

    def outcomes(self) -> dict[str, tuple[bool, float, str]]:
        """What the child built (node -> reused, seconds, key); its error, raised here, if it failed."""
        report = json.loads(self.result.read_text()) if self.result.is_file() else {}
        if self.process.returncode != 0 or "error" in report:
            kind, message = report.get("error", (None, None))
            if kind in REPORTED:
                raise REPORTED[kind](message)
            raise RuntimeError(f"stage {self.task.node} failed (exit {self.process.returncode}); its traceback is above")
        outcomes = {node: tuple(value) for node, value in report["outcomes"].items()}
        for node, (_, _, key) in outcomes.items():
            if key != self.ident_of(node)[1]:
                raise RuntimeError(f"stage {node}: the child computed key {key}, the plan {self.ident_of(node)[1]}")
        return outcomes

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)  # the child unwinds as on Ctrl-C: locks and work folders released
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
