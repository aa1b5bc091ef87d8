"""``cowvla analyze WHAT [OVERRIDES]``: the paper's figures and tables from real runs and artifacts.

Each analysis reads the latest matching artifact or run under ``paths.root`` unless told which
(``analysis.lme=DIR``, ``analysis.sweep=NAME``, ``analysis.ablations=[...]``), writes into
``<paths.root>/analysis/<WHAT>/`` (``analysis.out`` overrides it) and prints the files written.
It is tracked like a stage: local run files under ``paths.runs`` (stage ``analyze``) and, unless
``tracker=none``, a W&B run holding the PNGs.

    cowvla analyze motion-clusters analysis.n_clips=100 analysis.k=4
    cowvla analyze tables analysis.sweep=ablation_table
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from analysis import commands
from analysis.commands import Found, Written
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import runs_root
from cowvla.tracking import start_run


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


def analyze_command(args: list[str]) -> int:
    if not args or args[0].startswith("-"):
        raise UserError(f"analyze: name an analysis, one of {', '.join(ANALYSES)}")
    name, overrides = args[0], list(args[1:])
    if name not in ANALYSES:
        raise UserError(f"unknown analysis {name!r}: expected one of {', '.join(ANALYSES)}")
    analysis = ANALYSES[name]
    cfg = compose(overrides)
    found = analysis.find(cfg, overrides)  # before the run starts: a missing input leaves nothing behind
    for what, where in found.sources.items():
        print(f"{what}: {where}")
    for note in found.notes:
        print(f"note: {note}")
    out = output_dir(cfg, name)
    with start_run(cfg, "analyze", name, runs_root(cfg)) as run:
        written = analysis.run(cfg, found.value, out)
        for png in written.pngs:
            run.log_media(f"{name}/{png.stem}", png)
        run.summarize(written.metrics)
    print(f"cowvla analyze {name}: wrote {len(written.files)} files")
    for path in written.files:
        print(f"  {path}")
    return 0
