"""Closed-loop evaluation on the fixed initial states of a benchmark's suites.

Every task of every requested suite is run from its fixed evaluation initial states, many
episodes batched into one of the benchmark's environments (`Benchmark.make_env`; the built-in
tabletop world unless another benchmark is given); an episode ends at success or at its step limit. The result keeps one
record per episode and aggregates per task, per suite and overall, each with its episode
count and a Wilson 95 % interval.

Beside success, three measures rank policies whose success is still near the floor:
``progress`` (the fraction of the task's predicates that hold at the end), ``grasped_target``
(whether the gripper ever held the object of the task's first place predicate) and
``final_distance`` (table units from each place predicate's object to its region's centre at
the end, averaged over the task's place predicates). The last two are NaN for a task with no
place predicate (pressing the button), or where the benchmark cannot tell, and left out of
their aggregates.

    result = evaluate(RandomPolicy(0), suites=("goal",), episodes_per_task=20)
    print(result.format_table())
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from tqdm import tqdm

from cowvla.benchmarks import Benchmark, TaskSpec
from cowvla.benchmarks.tabletop import TabletopBenchmark
from cowvla.evaluation.policies import Policy, PrivilegedPolicy
from cowvla.evaluation.stats import mean_interval, wilson_interval
from cowvla.evaluation.video import write_video


@dataclass(frozen=True)
class EpisodeRecord:
    """One evaluated episode."""

    suite: str
    task_index: int
    task_name: str
    global_index: int
    seed: int
    success: bool
    steps: int
    progress: float
    grasped_target: float  # 1.0 / 0.0, NaN without a place predicate
    final_distance: float  # NaN without a place predicate


def _rate(successes: int, n: int) -> dict:
    low, high = wilson_interval(successes, n)
    return {"success": successes / n, "successes": successes, "n": n, "ci_low": low, "ci_high": high}


def _measures(frame: pd.DataFrame) -> dict:
    """Success with its Wilson interval, and the progress measures with theirs."""
    out = _rate(int(frame.success.sum()), len(frame))
    mean, low, high, _ = mean_interval(frame.progress)
    out["progress"] = {"mean": mean, "ci_low": max(0.0, low), "ci_high": min(1.0, high), "n": len(frame)}
    grasp = frame.grasped_target.dropna()
    if len(grasp):
        out["grasp"] = _rate(int(grasp.sum()), len(grasp))
    mean, low, high, n = mean_interval(frame.final_distance)
    if n:
        out["final_distance"] = {"mean": mean, "ci_low": low, "ci_high": high, "n": n}
    return out


class EvalResult:
    """Per-episode records and their aggregates.

    The average pools every episode (with the same number of episodes per suite, as here,
    it equals the mean of the suite success rates, the paper's "Avg" column).
    """

    def __init__(self, records: Sequence[EpisodeRecord]):
        if not records:
            raise ValueError("an evaluation result needs at least one episode record")
        self.records = list(records)

    def to_frame(self) -> pd.DataFrame:
        """One row per episode."""
        return pd.DataFrame([asdict(r) for r in self.records])

    def per_task(self) -> list[dict]:
        frame = self.to_frame()
        out = []
        for (suite, index, name), group in frame.groupby(["suite", "task_index", "task_name"], sort=False):
            out.append({"suite": suite, "index": int(index), "name": name, **_measures(group)})
        return out

    def per_suite(self) -> dict[str, dict]:
        frame = self.to_frame()
        return {suite: _measures(g) for suite, g in frame.groupby("suite", sort=False)}

    def average(self) -> dict:
        return _measures(self.to_frame())

    def summary(self) -> dict:
        """JSON-able: ``{"suites": {name: rate}, "average": rate, "tasks": [rate + names]}``."""
        return {"suites": self.per_suite(), "average": self.average(), "tasks": self.per_task()}

    def format_table(self, tasks: bool = False) -> str:
        """A printable table of suites and the average (and every task when ``tasks``)."""
        rows = [(name, r) for name, r in self.per_suite().items()] + [("average", self.average())]
        if tasks:
            rows = [(f"{t['suite']}/{t['index']} {t['name']}", t) for t in self.per_task()] + rows
        width = max(len(name) for name, _ in rows)
        lines = [f"{'':<{width}}  success      n   95% CI        progress   grasp", "-" * (width + 53)]
        for name, r in rows:
            grasp = f"{r['grasp']['success']:7.3f}" if "grasp" in r else "      -"
            lines.append(f"{name:<{width}}  {r['success']:7.3f}  {r['n']:5d}   [{r['ci_low']:.2f}, {r['ci_high']:.2f}]"
                         f"   {r['progress']['mean']:7.3f} {grasp}")
        return "\n".join(lines)


def evaluate(
    policy: Policy,
    suites: Sequence[str] | str = TabletopBenchmark.suites,
    episodes_per_task: int = 20,
    image_size: int = 64,
    batch_size: int = 100,
    video_dir: str | Path | None = None,
    n_videos: int = 0,
    progress: bool = True,
    initial_states: Mapping[int, Sequence[int]] | None = None,
    task_indices: Mapping[str, Sequence[int]] | None = None,
    clutter: float = 1.0,
    benchmark: Benchmark | None = None,
) -> EvalResult:
    """Run ``policy`` on the fixed evaluation states (or the given ones) of every task of ``suites``.

    Parameters:
        policy: a `Policy`; a `PrivilegedPolicy` is also bound to each batch's environment.
        suites: suite names (or one name).
        episodes_per_task: evaluation initial states per task (the first ``n`` of the benchmark's).
        image_size: render size the policy sees.
        batch_size: episodes stepped together.
        video_dir: where rollout mp4s go; needed when ``n_videos > 0``.
        n_videos: how many episodes to save, spread over tasks (first seed of each task first).
        progress: show a tqdm bar over episodes.
        initial_states: task global index -> initial states to start from instead of the
            evaluation ones (the first ``episodes_per_task`` of each), e.g. the demos' own
            seeds, to compare a policy on states it was trained from with held-out ones.
        task_indices: suite -> the indices of its tasks to run (a suite not named runs all).
        clutter: the tabletop's background clutter, when no ``benchmark`` is given.
        benchmark: whose tasks and environments to run; None: the tabletop world at ``clutter``.
    """
    benchmark = TabletopBenchmark(clutter) if benchmark is None else benchmark
    suites = (suites,) if isinstance(suites, str) else tuple(suites)
    if not suites:
        raise ValueError(f"no suites to evaluate; expected some of {', '.join(benchmark.suites)}")
    if batch_size < 1:
        raise ValueError(f"batch_size {batch_size} must be >= 1")
    if n_videos > 0 and video_dir is None:
        raise ValueError(f"n_videos={n_videos} needs a video_dir to write them to")
    jobs = [(task, seed, i) for task in benchmark.tasks(suites, task_indices)
            for i, seed in enumerate(_initial_states(benchmark, task, episodes_per_task, initial_states))]
    filmed = set(sorted(range(len(jobs)), key=lambda j: jobs[j][2])[:n_videos])
    records: list[EpisodeRecord] = []
    with tqdm(total=len(jobs), desc="eval episodes", disable=not progress) as bar:
        for start in range(0, len(jobs), batch_size):
            batch = jobs[start : start + batch_size]
            film = [j - start for j in range(start, start + len(batch)) if j in filmed]
            outcome = _run_batch(policy, benchmark, [t for t, _, _ in batch], [s for _, s, _ in batch], image_size, film)
            success, videos = outcome.success, outcome.videos
            for b, (task, seed, _) in enumerate(batch):
                records.append(EpisodeRecord(task.suite, task.index, task.name, task.global_index, seed, bool(success[b]),
                                             int(outcome.steps[b]), float(outcome.progress[b]),
                                             float(outcome.grasped_target[b]), float(outcome.final_distance[b])))
            for b, frames in videos.items():
                task, seed, _ = batch[b]
                outcome = "success" if success[b] else "fail"
                write_video(Path(video_dir) / f"{task.suite}_{task.index:02d}_{task.name}_{seed}_{outcome}.mp4", frames)
            bar.update(len(batch))
    return EvalResult(records)


def _initial_states(benchmark: Benchmark, task: TaskSpec, n: int, initial_states: Mapping[int, Sequence] | None) -> list:
    if initial_states is None:
        return benchmark.initial_states(task, n)
    seeds = list(initial_states.get(task.global_index, ()))
    if len(seeds) < n:
        raise ValueError(f"task {task.suite}/{task.name} has {len(seeds)} given initial states; expected at least {n}")
    return seeds[:n]


@dataclass
class _BatchOutcome:
    """Per-episode results of one batch, each ``(B,)``, and the frames of the filmed episodes."""

    success: np.ndarray
    steps: np.ndarray
    progress: np.ndarray
    grasped_target: np.ndarray
    final_distance: np.ndarray
    videos: dict[int, np.ndarray]


def _run_batch(policy: Policy, benchmark: Benchmark, tasks: list[TaskSpec], states: list, image_size: int,
               film: list[int]) -> _BatchOutcome:
    env = benchmark.make_env(tasks, image_size)
    obs = env.reset(states)
    if isinstance(policy, PrivilegedPolicy):
        policy.bind(env)
    policy.reset(tasks)
    frames: dict[int, list[np.ndarray]] = {b: [] for b in film}

    def record(members: list[int]) -> None:
        if members:
            for b, frame in zip(members, obs.main_views(members)):
                frames[b].append(frame)

    record(film)
    done = env.done
    while not done.all():
        running = ~done
        obs, success, done = env.step(policy.act(obs))
        record([b for b in film if running[b]])
    measures = env.measures()
    env.close()
    return _BatchOutcome(env.success, obs.step, measures["progress"], measures["grasped_target"],
                         measures["final_distance"], {b: np.stack(f) for b, f in frames.items()})
