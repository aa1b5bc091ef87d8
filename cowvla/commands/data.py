"""``cowvla data generate`` builds the benchmark dataset (stage ``data``); ``info`` describes one.

    cowvla data generate preset=smoke
    cowvla data info                     # the splits of the configured benchmark's dataset
    cowvla data info path/to/lerobot_ds  # any LeRobot v3.0 dataset directory (checked on open)
"""

from __future__ import annotations

from pathlib import Path

from cowvla.config.compose import compose
from cowvla.data.lerobot import LeRobotDataset
from cowvla.errors import UserError
from cowvla.stages.data import SPLITS
from cowvla.stages.pipeline import run_pipeline

ACTIONS = ("generate", "info")


def describe(dataset: LeRobotDataset, name: str) -> str:
    return (f"{name:<8} {dataset.num_episodes:5d} episodes {len(dataset):7d} frames  "
            f"actions={dataset.has_actions}  image={dataset.image_shape}  fps={dataset.fps:g}  {dataset.root}")


def usage() -> str:
    return "usage: cowvla data {generate,info} [OVERRIDES ...]\n\ngenerate: build the benchmark dataset (stage data); info: print its splits."


def run(args: list[str]) -> int:
    if not args or args[0] not in ACTIONS:
        raise UserError(f"data: expected one of {', '.join(ACTIONS)} (cowvla data generate [OVERRIDES])")
    action, rest = args[0], args[1:]
    if action == "info" and rest and "=" not in rest[0]:
        print(describe(LeRobotDataset(Path(rest[0])), Path(rest[0]).name))
        return 0
    artifact = run_pipeline(compose(rest), target="data")["data"].artifact
    if action == "info":
        for split in SPLITS:
            print(describe(LeRobotDataset(artifact.path / split), split))
    return 0
