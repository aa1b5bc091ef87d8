"""The analyses ``cowvla analyze WHAT`` runs (see `cowvla.commands.analyze`), by name.

Each analysis reads the latest matching artifact or run under ``paths.root`` unless told which
(``analysis.lme=DIR``, ``analysis.sweep=NAME``, ``analysis.ablations=[...]``) and writes into
``<paths.root>/analysis/<WHAT>/`` (``analysis.out`` overrides it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from analysis import commands
from analysis.commands import Found, Written


@dataclass(frozen=True)
class Analysis:
    """One ``cowvla analyze`` target.

    Parameters:
        description: one line for ``--help`` and error messages.
        find: ``(cfg, overrides) -> Found``; raises UserError when its inputs do not exist.
        run: ``(cfg, found.value, out_dir) -> Written``; computes and writes the files.
    """

    description: str
    find: Callable[[DictConfig, list[str]], Found]
    run: Callable[[DictConfig, Any, Path], Written]


ANALYSES: dict[str, Analysis] = {
    "motion-clusters": Analysis("latent-motion PCA trajectories clustered by KMeans, with example clips (appendix)",
                                commands.find_lme, commands.run_motion_clusters),
    "cross-recon": Analysis("structure of a still frame + motion of a demo clip; heatmap vs the arm (Fig. 4)",
                            commands.find_lme, commands.run_cross_recon),
    "sm-recon": Analysis("original / reconstruction / motion-only / structure-only of a clip (Fig. 3)",
                         commands.find_lme, commands.run_sm_recon),
    "future-frames": Analysis("future frames predicted by the pre-trained decoders vs the truth (Fig. 5)",
                              commands.find_future_frames, commands.run_future_frames),
    "efficiency": Analysis("pre-training throughput vs success, bubble = peak memory (Fig. 6)",
                           commands.find_efficiency, commands.run_efficiency),
    "sensitivity": Analysis("success vs N and l_a from the n_la_grid sweep (appendix)",
                            commands.find_sensitivity, commands.run_sensitivity),
    "policy-probes": Analysis("linear probes of a fine-tuned policy's decision state: end effector, object, goal, action",
                              commands.find_policy_probes, commands.run_policy_probes),
    "tables": Analysis("paper-shaped success table of a sweep, CSV/Markdown/LaTeX (Tables 3-6)",
                       commands.find_tables, commands.run_tables),
}


def output_dir(cfg: DictConfig, name: str) -> Path:
    return Path(cfg.analysis.out) if cfg.analysis.out else Path(cfg.paths.root) / "analysis" / name
