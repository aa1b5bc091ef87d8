"""``cowvla runs``: the local run registry as a table (pandas), filterable."""

from __future__ import annotations

import argparse
from pathlib import Path

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.tracking.registry import filter_runs, format_runs, load_runs

FORMATS = ("table", "csv", "md", "json")


def usage() -> str:
    return (
        "usage: cowvla runs [--group G] [--ablation A] [--stage S] [--format table|csv|md|json] [OVERRIDES ...]\n\n"
        "List local runs (one per executed stage) from paths.runs."
    )


def run(args: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="cowvla runs", add_help=False)
    parser.add_argument("--group")
    parser.add_argument("--ablation")
    parser.add_argument("--stage")
    parser.add_argument("--format", default="table")
    known, overrides = parser.parse_known_args(args)
    if known.format not in FORMATS:
        raise UserError(f"--format {known.format}: expected one of {', '.join(FORMATS)}")
    flags = [o for o in overrides if o.startswith("-")]
    if flags:
        raise UserError(f"unknown option {flags[0]}; expected --group, --ablation, --stage or --format")
    cfg = compose(overrides)
    frame = load_runs(Path(cfg.paths.root) / cfg.paths.runs)
    frame = filter_runs(frame, group=known.group, ablation=known.ablation, stage=known.stage)
    print(format_runs(frame, known.format))
    return 0
