"""A group's runs as the dashboards see them: what each stage logged, its media, its config.

Read from the local run files (``run.json``, ``metrics.jsonl``, ``summary.json``,
``media.jsonl``, ``config.yaml``), which hold the same names W&B gets.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from cowvla.errors import UserError
from cowvla.paths import sweep_names
from cowvla.config.sweeps import load_sweep
from cowvla.tracking.registry import load_runs

STEP_KEYS = {"step", "time"}


@dataclass
class GroupRuns:
    """The finished runs of one group.

    Parameters:
        name: the group (an experiment or a sweep name).
        sweep: the sweep file when the group is a sweep, else None.
        runs: one row per run (the registry's columns), oldest first.
        history: run id → the metric names its ``metrics.jsonl`` holds, in first-logged order.
        summary: run id → its ``summary.json``.
        media: run id → [(media name, file)] in logged order.
        tables: run id → the tables it logged (their CSV stems next to the run files).
        configs: run id → its resolved config.
    """

    name: str
    sweep: DictConfig | None
    runs: pd.DataFrame
    history: dict[str, list[str]]
    summary: dict[str, dict]
    media: dict[str, list[tuple[str, Path]]]
    tables: dict[str, list[str]]
    configs: dict[str, DictConfig]

    @property
    def row_keys(self) -> list[str]:
        """Config keys that tell the table's rows apart: the sweep's ``rows``; in an experiment, the
        ablation and, where its evaluations score several policies (`cowvla train`'s baselines), the policy."""
        if self.sweep is not None and "rows" in self.sweep:
            return list(self.sweep.rows)
        policies = {self.configs[run].eval.policy for run in self.of_stage("eval")}
        return ["ablation", *(["eval.policy"] if len(policies) > 1 else [])]

    @property
    def stages(self) -> list[str]:
        return list(dict.fromkeys(self.runs["stage"]))

    def of_stage(self, stage: str) -> list[str]:
        return self.runs.loc[self.runs["stage"] == stage, "run_id"].tolist()

    def stage_metrics(self, stage: str) -> list[str]:
        """Every metric name the runs of ``stage`` logged per step, in first-logged order."""
        return list(dict.fromkeys(k for run in self.of_stage(stage) for k in self.history[run]))

    def summary_keys(self, stage: str) -> set[str]:
        return {k for run in self.of_stage(stage) for k in self.summary[run]}

    def media_names(self, stage: str) -> list[str]:
        return list(dict.fromkeys(name for run in self.of_stage(stage) for name, _ in self.media[run]))

    @property
    def suites(self) -> list[str]:
        """The suites the eval runs scored, in their configs' order."""
        return list(dict.fromkeys(s for run in self.of_stage("eval") for s in self.configs[run].eval.suites
                                  if f"success/{s}" in self.summary[run]))

    def row_label(self, run_id: str) -> dict[str, object]:
        return {k: OmegaConf.select(self.configs[run_id], k) for k in self.row_keys}


def _jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.is_file() else []


def load_group(cfg: DictConfig, name: str) -> GroupRuns:
    """The finished runs of group ``name`` under ``paths.runs``; a group without one is a user error."""
    runs_root = Path(cfg.paths.root) / cfg.paths.runs
    runs = load_runs(runs_root)
    known = sorted(set(runs["group"].dropna().astype(str))) if "group" in runs else []
    runs = runs[(runs.get("group") == name) & (runs.get("status") == "finished")] if len(runs) else runs
    if runs.empty:
        raise UserError(f"group {name!r}: no finished runs under {runs_root}; "
                        f"expected an experiment or sweep name, one of {', '.join(known) or '(none yet)'}")
    runs = runs.reset_index(drop=True)
    history, summary, media, tables, configs = {}, {}, {}, {}, {}
    for run_id, folder in zip(runs["run_id"], runs["dir"]):
        folder = Path(folder)
        history[run_id] = list(dict.fromkeys(k for row in _jsonl(folder / "metrics.jsonl") for k in row if k not in STEP_KEYS))
        summary_file = folder / "summary.json"
        summary[run_id] = json.loads(summary_file.read_text()) if summary_file.is_file() else {}
        # relative to the run folder (an absolute path, as older runs wrote, is kept as it is)
        media[run_id] = [(row["name"], Path(os.path.normpath(folder / row["path"]))) for row in _jsonl(folder / "media.jsonl")]
        tables[run_id] = sorted(p.stem for p in folder.glob("*.csv"))
        configs[run_id] = OmegaConf.load(folder / "config.yaml")
    sweep = load_sweep(name) if name in sweep_names() else None
    return GroupRuns(name, sweep, runs, history, summary, media, tables, configs)
