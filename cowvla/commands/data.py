"""``cowvla data generate`` builds the benchmark dataset (stage ``data``); ``info`` describes one;
``import libero`` converts LIBERO's demo files into a dataset.

    cowvla data generate preset=smoke
    cowvla data info                     # the splits of the configured benchmark's dataset
    cowvla data info path/to/lerobot_ds  # any LeRobot v3.0 dataset directory (checked on open)
    cowvla data import libero datasets/libero_spatial --out data/libero_spatial [--drop-noops]
"""

from __future__ import annotations

from pathlib import Path

from cowvla.config.compose import compose
from cowvla.data.lerobot import LeRobotDataset
from cowvla.errors import UserError
from cowvla.stages.data import SPLITS
from cowvla.stages.pipeline import run_pipeline

ACTIONS = ("generate", "info", "import")
IMPORT_FORMATS = ("libero",)
IMPORT_USAGE = "cowvla data import libero FILE_OR_FOLDER... --out DIR [--drop-noops]"


def describe(dataset: LeRobotDataset, name: str) -> str:
    return (f"{name:<8} {dataset.num_episodes:5d} episodes {len(dataset):7d} frames  "
            f"actions={dataset.has_actions}  image={dataset.image_shape}  fps={dataset.fps:g}  {dataset.root}")


def usage() -> str:
    return ("usage: cowvla data {generate,info} [OVERRIDES ...]\n       " + IMPORT_USAGE + "\n\n"
            "generate: build the benchmark dataset (stage data); info: print its splits;\n"
            "import libero: LIBERO's HDF5 demo files (or folders of them) -> one LeRobot v3.0 dataset at DIR.")


def import_command(args: list[str]) -> int:
    from cowvla.benchmarks.libero_import import import_libero

    if not args or args[0] not in IMPORT_FORMATS:
        raise UserError(f"data import: expected a format, one of {', '.join(IMPORT_FORMATS)} ({IMPORT_USAGE})")
    paths, overrides, out, drop_noops = [], [], None, False
    rest = iter(args[1:])
    for arg in rest:
        if arg == "--out":
            out = next(rest, None)
        elif arg == "--drop-noops":
            drop_noops = True
        elif arg.startswith("-"):
            raise UserError(f"data import libero: unknown option {arg}; expected --out DIR or --drop-noops")
        elif "=" in arg:
            overrides.append(arg)
        else:
            paths.append(arg)
    compose(overrides, writes=False)  # the import reads no config, but a misspelt override still says so
    if not paths or out is None:
        raise UserError(f"data import libero: expected files and --out DIR ({IMPORT_USAGE})")
    report = import_libero(paths, Path(out), drop_noops=drop_noops)
    for note in report.notes:
        print(f"note: {note}")
    print(f"imported {report.demos} demos ({report.frames} frames, {len(report.tasks)} tasks) from {report.files} "
          f"file(s) into {out}" + (f"; dropped {report.noops_dropped} no-op steps" if drop_noops else ""))
    return 0


def run(args: list[str]) -> int:
    if not args or args[0] not in ACTIONS:
        raise UserError(f"data: expected one of {', '.join(ACTIONS)} (cowvla data generate [OVERRIDES])")
    action, rest = args[0], args[1:]
    if action == "import":
        return import_command(rest)
    if action == "info" and rest and "=" not in rest[0]:
        print(describe(LeRobotDataset(Path(rest[0])), Path(rest[0]).name))
        return 0
    artifact = run_pipeline(compose(rest), target="data")["data"].artifact
    if action == "info":
        for split in SPLITS:
            print(describe(LeRobotDataset(artifact.path / split), split))
    return 0
