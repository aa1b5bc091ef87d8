"""One tracked run per executed stage: local files always, W&B when enabled.

Local layout (``paths.runs/<run_id>/``): ``config.yaml`` (resolved Hydra config), ``run.json``
(stage, group, ablation, artifact key, status, times, code version), ``metrics.jsonl`` (one JSON
object per logged step), ``summary.json`` (final metrics) and ``media.jsonl`` (the name and file,
relative to the run folder, of every image or video logged, so dashboards and reports find them
without W&B). W&B gets the same: ``group`` = experiment or sweep, ``job_type`` = stage, tags = ablation and benchmark, config = resolved config, and
writes its offline files under ``<run_id>/wandb``.

W&B is a mirror, never a reason to lose a run: if it fails to start or fails mid-run, one
warning line goes to stderr, ``run.json`` records why, and the stage goes on with local files.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import finished_path, write_json_atomic
from cowvla.tracking.provenance import code_version, library_versions, seeds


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
        self._mirror(lambda run: run.log(metrics, step=step))

    def summarize(self, metrics: dict[str, Any]) -> None:
        self._summary.update({k: _jsonable(v) for k, v in metrics.items()})
        write_json_atomic(self.dir / "summary.json", self._summary)
        self._mirror(lambda run: run.summary.update(metrics))

    def log_table(self, name: str, frame) -> None:
        """A pandas DataFrame: CSV next to the run files, and a W&B table."""
        frame.to_csv(self.dir / f"{name}.csv", index=False)
        if self.wandb is not None:
            import wandb

            self._mirror(lambda run: run.log({name: wandb.Table(dataframe=frame)}))

    def log_media(self, name: str, path: Path) -> None:
        """An image (png) or a video (mp4) already written to disk."""
        # A stage writes into its artifact's work directory, renamed into place when it ends; the
        # path is kept relative to the run, so a moved output root keeps its reports' media.
        where = os.path.relpath(finished_path(Path(path).resolve()), self.dir.resolve())
        with open(self.dir / "media.jsonl", "a") as index:
            index.write(json.dumps({"name": name, "path": where}) + "\n")
        if self.wandb is None:
            return
        import wandb

        self._mirror(lambda run: run.log({name: wandb.Video(str(path), format="mp4") if str(path).endswith(".mp4")
                                          else wandb.Image(str(path))}))

    def finish(self, status: str = "finished") -> None:
        self.info.update(status=status, finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
        self._metrics_file.close()
        self._mirror(lambda run: run.finish(exit_code=0 if status == "finished" else 1))
        write_json_atomic(self.dir / "run.json", self.info)

    def _mirror(self, call: Callable[[Any], None]) -> None:
        """Send one thing to W&B; on the first failure warn once and go on with local files only."""
        if self.wandb is None:
            return
        try:
            call(self.wandb)
        except Exception as exc:  # any W&B failure: the local files are the record
            self.wandb = None
            self.info["wandb_error"] = _wandb_warning(exc, "mid-run", self.dir)
            _release_wandb()

    def __enter__(self) -> "TrackedRun":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.finish("finished" if exc_type is None else "failed")


def start_run(cfg: DictConfig, stage: str, key: str, runs_root: Path, inputs: dict[str, str] | None = None) -> TrackedRun:
    """Create the run directory and (unless ``tracker=none``) the W&B run for one stage.

    ``inputs`` are the keys of the artifacts the stage reads, by stage: with the code version,
    the seeds, the library versions and the resolved config they make ``run.json`` enough to
    reproduce the run (``cowvla runs show RUN`` prints them).
    """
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
        "seeds": seeds(cfg),
        "inputs": dict(inputs or {}),
        "libraries": library_versions(),
        "config": OmegaConf.to_container(cfg, resolve=True),
    }
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    write_json_atomic(run_dir / "run.json", info)
    wandb_run = None
    if cfg.tracker.kind == "wandb" and cfg.tracker.mode != "disabled":
        wandb_run = _start_wandb(cfg, run_dir, info, group, stage, tags)
    return TrackedRun(run_dir, info, cfg, wandb_run)


def _wandb_warning(exc: BaseException, when: str, run_dir: Path) -> str:
    """Print the one warning line for a W&B failure; returns what run.json records."""
    reason = f"{type(exc).__name__}: {(str(exc).strip().splitlines() or [''])[0]}"
    print(f"warning: W&B failed {when} ({reason}); the run goes on, tracked in local files only ({run_dir})",
          file=sys.stderr)
    return f"{when}: {reason}"


def _release_wandb() -> None:
    """Let go of a broken W&B service now, so that its exit hook prints no traceback later."""
    import wandb

    try:
        wandb.teardown()
    except Exception:  # the service is already gone: tearing down fails the same way, and that is fine
        pass


def _start_wandb(cfg: DictConfig, run_dir: Path, info: dict, group: str, stage: str, tags: list[str]) -> Any | None:
    import wandb

    os.environ.setdefault("WANDB_SILENT", "true")
    try:
        wandb_run = wandb.init(
            project=cfg.tracker.project,
            entity=cfg.tracker.entity,
            mode=cfg.tracker.mode,
            dir=str(run_dir),
            group=group,
            job_type=stage,
            tags=tags,
            name=info["run_id"],
            config=info["config"],
            reinit="finish_previous",
        )
    except Exception as exc:  # any W&B failure: the local files are the record
        info["wandb_error"] = _wandb_warning(exc, "at init", run_dir)
        write_json_atomic(run_dir / "run.json", info)
        _release_wandb()
        return None
    info["wandb_id"] = wandb_run.id
    write_json_atomic(run_dir / "run.json", info)
    return wandb_run
