"""The local run registry behind ``cowvla runs``: every ``run.json`` + ``summary.json`` as a table."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

COLUMNS = ["run_id", "group", "stage", "ablation", "preset", "status", "key", "started"]


def load_runs(runs_root: Path) -> pd.DataFrame:
    """One row per run, newest last; summary metrics as extra columns prefixed ``summary.``."""
    rows = []
    for info_path in sorted(Path(runs_root).glob("*/run.json")):
        info = json.loads(info_path.read_text())
        info.pop("config", None)  # the resolved config: `cowvla runs show RUN`, not a table column
        summary_path = info_path.with_name("summary.json")
        if summary_path.is_file():
            summary = json.loads(summary_path.read_text())
            info.update({f"summary.{k}": v for k, v in summary.items() if not isinstance(v, (dict, list))})
        info["dir"] = str(info_path.parent)
        rows.append(info)
    frame = pd.DataFrame(rows)
    if frame.empty:
        return pd.DataFrame(columns=COLUMNS)
    return frame.sort_values("started", kind="stable").reset_index(drop=True)


def filter_runs(frame: pd.DataFrame, **equals: str | None) -> pd.DataFrame:
    for column, value in equals.items():
        if value is not None:
            frame = frame[frame[column] == value] if column in frame else frame.iloc[0:0]
    return frame


def format_runs(frame: pd.DataFrame, fmt: str) -> str:
    if fmt == "json":
        return frame.to_json(orient="records", indent=2)
    if fmt == "csv":
        return frame.to_csv(index=False)
    shown = frame[[c for c in COLUMNS if c in frame]] if fmt in ("table", "md") else frame
    if fmt == "md":
        return shown.to_markdown(index=False)
    return shown.to_string(index=False) if len(shown) else "(no runs)"
