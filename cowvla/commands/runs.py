"""``cowvla runs``: the local run registry as a table (pandas), filterable; ``runs show RUN``: one run's record.

``cowvla runs show RUN`` prints what reproduces the run, from its ``run.json``: the code version,
the seeds, the input artifacts' keys, the library versions and the resolved config. ``RUN`` is
a run id or any part of one that matches a single run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from omegaconf import OmegaConf

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.tracking.registry import filter_runs, format_runs, load_runs

FORMATS = ("table", "csv", "md", "json")


def usage() -> str:
    return (
        "usage: cowvla runs [--group G] [--ablation A] [--stage S] [--format table|csv|md|json] [OVERRIDES ...]\n"
        "       cowvla runs show RUN [OVERRIDES ...]\n\n"
        "List local runs (one per executed stage) from paths.runs; `show` prints one run's record\n"
        "(code version, seeds, input artifact keys, library versions, resolved config)."
    )


def find_run(runs_root: Path, name: str) -> Path:
    """The run directory whose id is ``name``, or the only one containing it."""
    matches = [p.parent for p in sorted(runs_root.glob("*/run.json")) if name == p.parent.name]
    matches = matches or [p.parent for p in sorted(runs_root.glob("*/run.json")) if name in p.parent.name]
    if len(matches) != 1:
        found = "no run" if not matches else f"{len(matches)} runs ({', '.join(m.name for m in matches[:3])}, ...)"
        raise UserError(f"runs show {name}: {found} under {runs_root} match; expected a run id as `cowvla runs` lists it")
    return matches[0]


def show(info: dict) -> str:
    """A run's record as text: identity, code version, seeds, inputs, libraries, then the config."""
    lines = [f"{k}: {info[k]}" for k in ("run_id", "stage", "key", "status", "started", "finished") if k in info]
    for section in ("code", "seeds", "inputs", "libraries"):
        lines.append(f"{section}:")
        lines += [f"  {k}: {v}" for k, v in info.get(section, {}).items()] or ["  (none)"]
    lines += ["config:", OmegaConf.to_yaml(OmegaConf.create(info.get("config", {}))).rstrip()]
    return "\n".join(lines)


def run(args: list[str]) -> int:
    if args and args[0] == "show":
        if len(args) < 2 or "=" in args[1]:
            raise UserError("runs show: expected a run id (cowvla runs show RUN [OVERRIDES ...])")
        cfg = compose(args[2:])
        run_dir = find_run(Path(cfg.paths.root) / cfg.paths.runs, args[1])
        print(show(json.loads((run_dir / "run.json").read_text())))
        return 0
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
