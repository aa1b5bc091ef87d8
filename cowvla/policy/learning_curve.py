"""Closed-loop success of the decoder while it co-fine-tunes: the learning curve.

Every ``curve_every`` steps (at a checkpoint, so a resumed run has the earlier points on disk)
the model being trained, wrapped in a `VLAPolicy`, runs on the first
``episodes_per_task`` evaluation states of every task; one row per point goes to
``learning_curve.csv`` in the artifact and ``curve/*`` to the tracker. The points use the
evaluation's own initial states and only report: nothing is selected on them.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from cowvla.evaluation import evaluate
from cowvla.policy.vla_policy import VLAPolicy

CURVE_FILE = "learning_curve.csv"


class LearningCurve:
    """Callable ``curve(step)``: evaluate the policy's decoder now and record the point.

    Parameters:
        policy: a `VLAPolicy` around the decoder being trained.
        suites: suites evaluated.
        episodes_per_task: evaluation states per task at each point.
        image_size: render size.
        task_indices, clutter, benchmark: the task subset, and the benchmark (see `evaluate`).
        every: steps between points; a call at another step does nothing.
        path: the CSV (rows already there, from before a resume, are kept).
        tracker: a run tracker or None.
    """

    def __init__(self, policy: VLAPolicy, suites: list[str], episodes_per_task: int, image_size: int, every: int,
                 path: Path, tracker=None, task_indices=None, clutter: float = 1.0, benchmark=None):
        if every < 1 or episodes_per_task < 1:
            raise ValueError(f"curve every={every} and episodes_per_task={episodes_per_task} must be >= 1")
        self.policy, self.suites, self.episodes_per_task, self.image_size = policy, list(suites), episodes_per_task, image_size
        self.every, self.path, self.tracker = every, path, tracker
        self.task_indices, self.clutter, self.benchmark = task_indices, clutter, benchmark

    def __call__(self, step: int, force: bool = False) -> None:
        if step % self.every and not force:
            return
        decoder = self.policy.decoder
        was_training = decoder.training
        decoder.eval()
        self.policy.reset_decode_stats()
        try:
            result = evaluate(self.policy, self.suites, self.episodes_per_task, self.image_size, progress=False,
                              task_indices=self.task_indices, clutter=self.clutter, benchmark=self.benchmark)
        finally:
            decoder.train(was_training)
        average = result.average()
        row = {"step": step, "success": average["success"], "n": average["n"], "ci_low": average["ci_low"],
               "ci_high": average["ci_high"],
               **{f"success/{name}": r["success"] for name, r in result.per_suite().items()},
               "repair_rate": self.policy.decode_stats["repair_rate"]}
        rows = self.rows()
        rows = rows[rows.step != step] if len(rows) else rows
        pd.concat([rows, pd.DataFrame([row])], ignore_index=True).to_csv(self.path, index=False)
        if self.tracker is not None:
            self.tracker.log({f"curve/{k}": v for k, v in row.items() if k != "step"}, step=step)
        print(f"[curve] step {step}: closed-loop success {row['success']:.3f} "
              f"[{row['ci_low']:.2f}, {row['ci_high']:.2f}] over {row['n']} episodes", flush=True)

    def rows(self) -> pd.DataFrame:
        return pd.read_csv(self.path) if self.path.is_file() else pd.DataFrame()
