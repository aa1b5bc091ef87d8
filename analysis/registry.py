"""The analyses ``cowvla analyze WHAT`` runs (see `cowvla.commands.analyze`), by name.

Each is a module with ``DESCRIPTION``, ``find`` and ``run`` (`analysis.base`). It reads the
latest matching artifact or run under ``paths.root`` unless told which (``analysis.lme=DIR``,
``analysis.sweep=NAME``, ``analysis.ablations=[...]``) and writes into
``<paths.root>/analysis/<WHAT>/`` (``analysis.out`` overrides it). A new analysis is a module
and one entry here.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

from omegaconf import DictConfig

from . import (cross_recon, efficiency, future_frames, motion_clusters, policy_probes, sensitivity, sm_recon,
                      tables)

ANALYSES: dict[str, ModuleType] = {
    "motion-clusters": motion_clusters,
    "cross-recon": cross_recon,
    "sm-recon": sm_recon,
    "future-frames": future_frames,
    "efficiency": efficiency,
    "sensitivity": sensitivity,
    "policy-probes": policy_probes,
    "tables": tables,
}


def output_dir(cfg: DictConfig, name: str) -> Path:
    return Path(cfg.analysis.out) if cfg.analysis.out else Path(cfg.paths.root) / "analysis" / name
