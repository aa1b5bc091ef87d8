"""``cowvla dashboard GROUP``: W&B workspace and report definitions for an experiment or sweep.

Built from the group's local run files, offline. Without ``--save`` they are written as JSON
next to the sweep's table (``paths.root/sweeps/NAME/``; an experiment's go to
``paths.root/dashboards/NAME/``) and ``cowvla dashboard --push FILE`` saves one later; with
``--save`` they are saved to W&B at once (``tracker=wandb_online``'s entity and project,
credentials as W&B reads them).

    cowvla dashboard lambda_grid
    cowvla dashboard --push outputs/sweeps/lambda_grid/lambda_grid_workspace.json
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cowvla.config.compose import compose
from cowvla.dashboards.definitions import push, write_definition
from cowvla.dashboards.group_runs import load_group
from cowvla.dashboards.report import build_report
from cowvla.dashboards.workspace import build_workspace
from cowvla.errors import UserError


def usage() -> str:
    return (
        "usage: cowvla dashboard GROUP [--save] [--job-type S ...] [--tag T ...] [OVERRIDES ...]\n"
        "       cowvla dashboard --push FILE\n\n"
        "W&B workspace and report definitions for an experiment or sweep, from its local runs; written\n"
        "as JSON next to the sweep's table, or saved to W&B with --save. --push saves a written file.\n"
        "--job-type and --tag narrow the workspace's run filter (default: every stage and tag of the group)."
    )


def output_dir(cfg, group) -> Path:
    root = Path(cfg.paths.root)
    return root / "sweeps" / group.name if group.sweep is not None else root / "dashboards" / group.name


def run(args: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="cowvla dashboard", add_help=False)
    parser.add_argument("--push", type=Path)
    parser.add_argument("--save", action="store_true")
    parser.add_argument("--job-type", action="append")
    parser.add_argument("--tag", action="append")
    known, rest = parser.parse_known_args(args)
    flags = [a for a in rest if a.startswith("-")]
    if flags:
        raise UserError(f"dashboard: unknown option {flags[0]}; expected --save, --push, --job-type or --tag")
    if known.push is not None:
        if rest:
            raise UserError(f"dashboard --push FILE takes nothing else; got {' '.join(rest)}")
        print(f"saved: {push(known.push)}")
        return 0
    if not rest or "=" in rest[0]:
        raise UserError("dashboard: name a group (an experiment or sweep), or --push FILE")
    name, overrides = rest[0], rest[1:]
    cfg = compose(overrides)
    group = load_group(cfg, name)
    entity, project = cfg.tracker.entity, cfg.tracker.project
    views = {"workspace": build_workspace(group, entity or "", project, known.job_type, known.tag)}
    table = Path(cfg.paths.root) / "sweeps" / name / f"{name}.md"
    views["report"] = build_report(group, entity or "", project, table.read_text() if table.is_file() else None)
    out = output_dir(cfg, group)
    files = [write_definition(out / f"{name}_{kind}.json", view, name, entity) for kind, view in views.items()]
    for path in files:
        print(f"{path.stem.rsplit('_', 1)[1]}: {path}")
        if known.save:
            print(f"  saved: {push(path)}")
    return 0
