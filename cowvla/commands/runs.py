"""``cowvla runs``: the local run registry as a table (pandas), filterable; ``show`` and ``rerun`` one run.

``cowvla runs show RUN`` prints what reproduces the run, from its ``run.json``: the code version,
the seeds, the input artifacts' keys, the library versions and the resolved config.
``cowvla runs rerun RUN [OVERRIDES]`` runs the pipeline again from that recorded config (up to
the run's stage, reusing what is cached; ``stages.force=[STAGE]`` builds it again), with
``paths.*`` and any override given taken from the command line. ``RUN`` is a run id or any
part of one that matches a single run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import plan_keys, run_pipeline
from cowvla.stages.registry import STAGE_NAMES, STAGES
from cowvla.tracking.provenance import code_version
from cowvla.tracking.registry import filter_runs, format_runs, load_runs

FORMATS = ("table", "csv", "md", "json")


def usage() -> str:
    return (
        "usage: cowvla runs [--group G] [--ablation A] [--stage S] [--format table|csv|md|json] [OVERRIDES ...]\n"
        "       cowvla runs show RUN [OVERRIDES ...]\n"
        "       cowvla runs rerun RUN [OVERRIDES ...]\n\n"
        "List local runs (one per executed stage) from paths.runs; `show` prints one run's record\n"
        "(code version, seeds, input artifact keys, library versions, resolved config); `rerun` runs\n"
        "the pipeline again from that record, reusing what is cached (stages.force=[STAGE] rebuilds)."
    )


def find_run(runs_root: Path, name: str, action: str = "show") -> Path:
    """The run directory whose id is ``name``, or the only one containing it."""
    matches = [p.parent for p in sorted(runs_root.glob("*/run.json")) if name == p.parent.name]
    matches = matches or [p.parent for p in sorted(runs_root.glob("*/run.json")) if name in p.parent.name]
    if len(matches) != 1:
        found = "no run" if not matches else f"{len(matches)} runs ({', '.join(m.name for m in matches[:3])}, ...)"
        raise UserError(f"runs {action} {name}: {found} under {runs_root} match; expected a run id as `cowvla runs` lists it")
    return matches[0]


def show(info: dict) -> str:
    """A run's record as text: identity, code version, seeds, inputs, libraries, then the config."""
    lines = [f"{k}: {info[k]}" for k in ("run_id", "stage", "key", "status", "started", "finished") if k in info]
    for section in ("code", "seeds", "inputs", "libraries"):
        lines.append(f"{section}:")
        lines += [f"  {k}: {v}" for k, v in info.get(section, {}).items()] or ["  (none)"]
    lines += ["config:", OmegaConf.to_yaml(OmegaConf.create(info.get("config", {}))).rstrip()]
    return "\n".join(lines)


def rerun(info: dict, now: DictConfig, overrides: list[str]) -> None:
    """Run the recorded config again up to the run's stage; ``paths`` and ``overrides`` from ``now``."""
    nodes = [name for name, stage in STAGES.items() if stage.name == info["stage"]]
    if not nodes:
        raise UserError(f"runs rerun {info['run_id']}: a {info['stage']} run is not a pipeline stage; "
                        f"expected a run of one of {', '.join(STAGE_NAMES)}")
    cfg = OmegaConf.create(info["config"])
    cfg.paths = now.paths
    for item in overrides:
        key = item.lstrip("+").split("=", 1)[0]
        OmegaConf.update(cfg, key, OmegaConf.select(now, key), force_add=True)
    keys = plan_keys(cfg, nodes[-1])
    node = next((n for n in nodes if keys.get(n) == info["key"]), nodes[-1])
    if keys.get(node) != info["key"]:
        print(f"note: the {node} key is now {keys.get(node)}, recorded {info['key']}: this code version "
              "builds it differently", file=sys.stderr)
    recorded, current = info.get("code", {}), code_version()
    if recorded.get("git_commit", recorded.get("package")) != current.get("git_commit", current.get("package")):
        print(f"note: recorded with code {recorded}, rerunning with {current}", file=sys.stderr)
    run_pipeline(cfg, target=node)


def run(args: list[str]) -> int:
    if args and args[0] in ("show", "rerun"):
        action = args[0]
        if len(args) < 2 or "=" in args[1]:
            raise UserError(f"runs {action}: expected a run id (cowvla runs {action} RUN [OVERRIDES ...])")
        now = compose(args[2:], writes=action == "rerun")
        run_dir = find_run(Path(now.paths.root) / now.paths.runs, args[1], action)
        info = json.loads((run_dir / "run.json").read_text())
        if action == "show":
            print(show(info))
        else:
            rerun(info, now, args[2:])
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
    cfg = compose(overrides, writes=False)
    frame = load_runs(Path(cfg.paths.root) / cfg.paths.runs)
    frame = filter_runs(frame, group=known.group, ablation=known.ablation, stage=known.stage)
    print(format_runs(frame, known.format))
    return 0
