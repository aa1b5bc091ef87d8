"""What a run needs to be reproduced: the code version, the seeds and the library versions.

Every ``run.json`` carries these (see :func:`cowvla.tracking.run.start_run`), beside the
resolved config and the keys of the run's input artifacts.
"""

from __future__ import annotations

import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

# The libraries whose versions change results or file formats.
LIBRARIES = ("torch", "numpy", "transformers", "diffusers", "hydra-core", "omegaconf", "wandb", "safetensors",
             "optuna", "pandas")
_CHECKOUT = Path(__file__).resolve().parents[2]


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(_CHECKOUT), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


@lru_cache
def code_version() -> dict[str, Any]:
    """The git commit and a dirty flag in a checkout; the installed package version otherwise."""
    version = {"package": metadata.version("cowvla")}
    commit = _git("rev-parse", "HEAD") if (_CHECKOUT / ".git").exists() else None
    if commit:
        version.update(git_commit=commit, git_dirty=bool(_git("status", "--porcelain", "--untracked-files=no")))
    return version


@lru_cache
def library_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def seeds(cfg: DictConfig) -> dict[str, int]:
    """Every ``seed`` key of the resolved config, by its dotted path (``seed``, ``analysis.seed``, ...)."""
    found: dict[str, int] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                path = f"{prefix}{k}"
                if k == "seed" and isinstance(v, int):
                    found[path] = v
                walk(v, path + ".")

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    return found
