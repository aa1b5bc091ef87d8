"""``cowvla report GROUP``: one self-contained HTML page of an experiment or sweep.

Written to ``paths.root/reports/GROUP.html`` from the local run files (no W&B needed): the
results table with intervals, learning curves, losses, efficiency, analysis figures (those of
``cowvla analyze ... experiment=GROUP`` and the sweep's own), rollout videos, configs and code.
"""

from __future__ import annotations

from pathlib import Path

from cowvla.config.compose import compose
from cowvla.dashboards.group_runs import load_group
from cowvla.dashboards.html_report import write_report
from cowvla.errors import UserError


def usage() -> str:
    return (
        "usage: cowvla report GROUP [OVERRIDES ...]\n\n"
        "One self-contained HTML page of an experiment or sweep, under paths.root/reports/."
    )


def run(args: list[str]) -> int:
    if not args or args[0].startswith("-") or "=" in args[0]:
        raise UserError("report: name a group (an experiment or sweep name)")
    name, overrides = args[0], args[1:]
    cfg = compose(overrides)
    group = load_group(cfg, name)
    root = Path(cfg.paths.root)
    sweep_figures = sorted((root / "sweeps" / name).glob("*.png"))
    print(f"report: {write_report(group, root / 'reports', sweep_figures)}")
    return 0
