"""What every analysis module has: ``DESCRIPTION``, ``find(cfg, overrides) -> Found`` (its inputs,
or a `UserError` before anything is written) and ``run(cfg, found.value, out) -> Written``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cowvla.artifacts import write_json_atomic
from cowvla.errors import UserError


@dataclass
class Found:
    """What ``find`` located: the value ``run`` takes, where it came from, what was skipped."""

    value: Any
    sources: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class Written:
    """What ``run`` wrote, and the headline numbers (the run's summary)."""

    files: list[Path]
    metrics: dict[str, float] = field(default_factory=dict)

    @property
    def pngs(self) -> list[Path]:
        return [f for f in self.files if f.suffix == ".png"]


def at_least(key: str, value: int, low: int) -> None:
    if value < low:
        raise UserError(f"{key}={value}: must be >= {low}")


def write_json(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, data)
    return path
