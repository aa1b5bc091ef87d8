"""Success against the number of action-labelled demos per task, one line per variant.

Beyond the paper: the data-efficiency sweep (``sweeps/data_efficiency.yaml``) co-fine-tunes
``wo_la`` (no pre-training) and ``motion_cot`` (latent-motion pre-training on action-free
video) on 5, 10, 25 and 100 demos per task; the figure shows what pre-training buys when
labelled demos are scarce, the paper's premise, with Wilson 95 % intervals on the average.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ._figure import FigureFiles, new_figure, save_figure
from .tables import wilson_interval


def average_success(long: pd.DataFrame, x: str, line: str) -> pd.DataFrame:
    """Pool every suite's episodes per (line, x): ``successes``, ``n``, ``success``, ``ci_low``, ``ci_high``."""
    pooled = long.groupby([line, x], as_index=False)[["successes", "n"]].sum()
    pooled["success"] = pooled.successes / pooled.n
    bounds = [wilson_interval(int(s), int(n)) for s, n in zip(pooled.successes, pooled.n)]
    pooled["ci_low"], pooled["ci_high"] = zip(*bounds) if bounds else ((), ())
    return pooled.sort_values([line, x], ignore_index=True)


def plot_data_efficiency(long: pd.DataFrame, x: str, line: str, out_dir: str | Path, stem: str) -> FigureFiles:
    """The line plot (log x axis) and its data as CSV."""
    data = average_success(long, x, line)
    fig = new_figure(5.0, 3.6)
    ax = fig.add_subplot()
    for name, group in data.groupby(line, sort=False):
        errors = [group.success - group.ci_low, group.ci_high - group.success]
        ax.errorbar(group[x], group.success, yerr=errors, marker="o", capsize=3, label=str(name))
    ax.set_xscale("log")
    ax.set_xticks(sorted(data[x].unique()), [str(v) for v in sorted(data[x].unique())])
    ax.set_xlabel(x.split(".")[-1].replace("_", " "))
    ax.set_ylabel("average success (95% CI)")
    ax.set_ylim(0, 1)
    ax.legend()
    return save_figure(fig, data, out_dir, stem)
