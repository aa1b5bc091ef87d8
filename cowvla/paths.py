"""Where the shipped configuration lives.

``conf/`` and ``sweeps/`` sit at the top of the checkout; a wheel ships them inside the package
as ``cowvla/_conf`` and ``cowvla/_sweeps``. ``COWVLA_SWEEPS_DIR`` points ``cowvla sweep`` at a
folder of your own sweep files instead.
"""

from __future__ import annotations

import os
from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _shipped(name: str) -> Path:
    """``cowvla/_<name>`` in an installed wheel, else ``<name>/`` beside the package (a checkout)."""
    path = _PACKAGE / f"_{name}"
    return path if path.is_dir() else _PACKAGE.parent / name


def config_dir() -> Path:
    """The Hydra config tree (``conf/``)."""
    return _shipped("conf")


def sweeps_dir() -> Path:
    """The sweep definitions (``sweeps/``, or ``$COWVLA_SWEEPS_DIR``)."""
    path = Path(os.environ["COWVLA_SWEEPS_DIR"]) if os.environ.get("COWVLA_SWEEPS_DIR") else _shipped("sweeps")
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no sweeps folder; is cowvla installed correctly?")
    return path


def ablation_names() -> list[str]:
    return sorted(p.stem for p in (config_dir() / "ablation").glob("*.yaml"))


def sweep_names() -> list[str]:
    return sorted(p.stem for p in sweeps_dir().glob("*.yaml"))
