"""One tracked run per executed stage: local files always, W&B when enabled.

Local layout (``paths.runs/<run_id>/``): ``config.yaml`` (resolved Hydra config), ``run.json``
(stage, group, ablation, artifact key, status, times, code version), ``metrics.jsonl`` (one JSON
object per logged step), ``summary.json`` (final metrics) and ``media.jsonl`` (the name and file of
every image or video logged, so dashboards and reports find them without W&B). W&B gets the same: ``group`` = experiment
or sweep, ``job_type`` = stage, tags = ablation and benchmark, config = resolved config, and
writes its offline files under ``<run_id>/wandb``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import time
import uuid
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

import cowvla
from cowvla.artifacts import finished_path, write_json_atomic


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


class TrackedRun:
    """Local run files plus an optional W&B run."""

    def __init__(self, run_dir: Path, info: dict, cfg: DictConfig, wandb_run: Any | None):
        self.dir = run_dir
        self.info = info
        self.cfg = cfg
        self.wandb = wandb_run
        self._summary: dict[str, Any] = {}
        self._metrics_file = open(run_dir / "metrics.jsonl", "a")

    def log(self, metrics: dict[str, Any], step: int | None = None) -> None:
        row = {k: _jsonable(v) for k, v in metrics.items()}
        if step is not None:
            row["step"] = step
        row["time"] = round(time.time(), 3)
        self._metrics_file.write(json.dumps(row) + "\n")
        self._metrics_file.flush()
        if self.wandb is not None:
            self.wandb.log(metrics, step=step)

    def summarize(self, metrics: dict[str, Any]) -> None:
        self._summary.update({k: _jsonable(v) for k, v in metrics.items()})
        write_json_atomic(self.dir / "summary.json", self._summary)
        if self.wandb is not None:
            self.wandb.summary.update(metrics)

    def log_table(self, name: str, frame) -> None:
        """A pandas DataFrame: CSV next to the run files, and a W&B table."""
        frame.to_csv(self.dir / f"{name}.csv", index=False)
        if self.wandb is not None:
            import wandb

            self.wandb.log({name: wandb.Table(dataframe=frame)})

    def log_media(self, name: str, path: Path) -> None:
        """An image (png) or a video (mp4) already written to disk."""
        with open(self.dir / "media.jsonl", "a") as index:
            # a stage writes into its artifact's work directory, renamed into place when it ends
            index.write(json.dumps({"name": name, "path": str(finished_path(Path(path).resolve()))}) + "\n")
        if self.wandb is None:
            return
        import wandb

        media = wandb.Video(str(path), format="mp4") if str(path).endswith(".mp4") else wandb.Image(str(path))
        self.wandb.log({name: media})

    def finish(self, status: str = "finished") -> None:
        self.info.update(status=status, finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
        write_json_atomic(self.dir / "run.json", self.info)
        self._metrics_file.close()
        if self.wandb is not None:
            self.wandb.finish(exit_code=0 if status == "finished" else 1)

    def __enter__(self) -> "TrackedRun":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.finish("finished" if exc_type is None else "failed")


def code_version() -> dict:
    """The package version and, in a git checkout, the commit and whether files differ from it."""
    checkout = Path(cowvla.__file__).resolve().parents[1]
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=checkout, capture_output=True, text=True,
                                timeout=10).stdout.strip() or None
        dirty = bool(commit) and bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                                     cwd=checkout, capture_output=True, text=True, timeout=10).stdout.strip())
    except (OSError, subprocess.SubprocessError):  # no git on this machine: the version alone
        commit, dirty = None, False
    return {"version": cowvla.__version__, "commit": commit, "dirty": dirty}


def start_run(cfg: DictConfig, stage: str, key: str, runs_root: Path) -> TrackedRun:
    """Create the run directory and (unless ``tracker=none``) the W&B run for one stage."""
    run_id = f"{time.strftime('%Y%m%d-%H%M%S')}-{stage}-{key[:8]}-{uuid.uuid4().hex[:4]}"
    run_dir = runs_root / run_id
    run_dir.mkdir(parents=True, exist_ok=False)
    group = cfg.get("sweep", {}).get("group") or cfg.experiment
    tags = [t for t in (cfg.ablation, cfg.benchmark.name, cfg.preset) if t]
    info = {
        "run_id": run_id,
        "stage": stage,
        "key": key,
        "group": group,
        "ablation": cfg.ablation,
        "benchmark": cfg.benchmark.name,
        "preset": cfg.preset,
        "tags": tags,
        "status": "running",
        "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "code": code_version(),
    }
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    write_json_atomic(run_dir / "run.json", info)
    wandb_run = None
    if cfg.tracker.kind == "wandb" and cfg.tracker.mode != "disabled":
        import wandb

        os.environ.setdefault("WANDB_SILENT", "true")
        wandb_run = wandb.init(
            project=cfg.tracker.project,
            entity=cfg.tracker.entity,
            mode=cfg.tracker.mode,
            dir=str(run_dir),
            group=group,
            job_type=stage,
            tags=tags,
            name=run_id,
            config=OmegaConf.to_container(cfg, resolve=True),
            reinit="finish_previous",
        )
        info["wandb_id"] = wandb_run.id
        write_json_atomic(run_dir / "run.json", info)
    return TrackedRun(run_dir, info, cfg, wandb_run)
