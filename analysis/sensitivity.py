"""Sensitivity of success to the number of keyframes N and the action chunk size l_a.

Reproduces the appendix figure "Sensitivity analysis of N and l_a on LIBERO" (`fig:sensitivity`):
left, success versus N at a fixed l_a; right, success versus l_a at a fixed N; one line per suite
plus their average. By default each curve is the slice through the best (N, l_a) cell, which is
how the paper reads its grid (both curves peak at N=2, l_a=10), and which stays valid when only
a cross of the grid (one row and one column) was run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from ._figure import FigureFiles, new_figure, save_figure
from .base import Found, Written
from .sources import SweepResults, sweep_results
from cowvla.errors import UserError


AVERAGE = "Average"


def suite_means(df: pd.DataFrame) -> pd.DataFrame:
    """Mean success per (N, l_a, suite) over repeats, plus an ``Average`` suite per (N, l_a)."""
    rank = {suite: i for i, suite in enumerate(pd.unique(df["suite"]))}  # keep the caller's suite order
    per_suite = df.groupby(["N", "l_a", "suite"], as_index=False)["success"].mean()
    per_suite = per_suite.sort_values(["N", "l_a", "suite"], key=lambda c: c.map(rank) if c.name == "suite" else c)
    average = per_suite.groupby(["N", "l_a"], as_index=False)["success"].mean().assign(suite=AVERAGE)
    return pd.concat([per_suite, average], ignore_index=True)


def best_setting(df: pd.DataFrame) -> tuple[int, int]:
    """The (N, l_a) with the highest success averaged over suites (first on ties)."""
    average = suite_means(df).query("suite == @AVERAGE").sort_values(["N", "l_a"])
    best = average.loc[average["success"].idxmax()]
    return int(best["N"]), int(best["l_a"])


@dataclass
class SensitivityCurves:
    """The two slices of the (N, l_a) grid; frames have columns (N or l_a, suite, success).

    Parameters:
        vs_N: success versus N at ``l_a``.
        vs_l_a: success versus l_a at ``N``.
        N: the keyframe count ``vs_l_a`` is taken at.
        l_a: the chunk size ``vs_N`` is taken at.
    """

    vs_N: pd.DataFrame
    vs_l_a: pd.DataFrame
    N: int
    l_a: int


def sensitivity_curves(df: pd.DataFrame, N: int | None = None, l_a: int | None = None) -> SensitivityCurves:
    """Slice the grid through (``N``, ``l_a``); ``None`` takes that value from `best_setting`."""
    best_n, best_l = best_setting(df)
    N = best_n if N is None else N
    l_a = best_l if l_a is None else l_a
    means = suite_means(df)
    vs_n = means[means["l_a"] == l_a].drop(columns="l_a").reset_index(drop=True)
    vs_l = means[means["N"] == N].drop(columns="N").reset_index(drop=True)
    if vs_n.empty or vs_l.empty:
        raise ValueError(f"no runs at l_a={l_a} or at N={N}")
    return SensitivityCurves(vs_n, vs_l, N, l_a)


def plot_sensitivity(
    df: pd.DataFrame, out_dir: str | Path, N: int | None = None, l_a: int | None = None, stem: str = "sensitivity"
) -> FigureFiles:
    """Two panels from ``df`` (columns N, l_a, suite, success); the CSV holds both curves."""
    curves = sensitivity_curves(df, N, l_a)
    fig = new_figure(9.0, 3.6)
    axes = fig.subplots(1, 2)
    panels = (
        (axes[0], curves.vs_N, "N", "$N$", f"$l_a$ = {curves.l_a}"),
        (axes[1], curves.vs_l_a, "l_a", "$l_a$", f"$N$ = {curves.N}"),
    )
    for ax, curve, x, label, title in panels:
        for suite, part in curve.groupby("suite", sort=False):
            average = suite == AVERAGE
            style = dict(lw=2.5, color="k", ls="--") if average else dict(lw=1.2)
            ax.plot(part[x], part["success"], marker="o", label=suite, **style)
        ax.set_xticks(sorted(curve[x].unique()))
        ax.set_xlabel(label)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[1].legend(fontsize=8)
    data = pd.concat(
        [curves.vs_N.assign(panel="vs_N", l_a=curves.l_a), curves.vs_l_a.assign(panel="vs_l_a", N=curves.N)],
        ignore_index=True,
    )
    return save_figure(fig, data[["panel", "N", "l_a", "suite", "success"]], out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'success vs N and l_a from the n_la_grid sweep (appendix)'


SENSITIVITY_ROWS = {"finetune.n_keyframes": "N", "finetune.chunk_len": "l_a"}


def find(cfg: DictConfig, overrides: list[str]) -> Found:
    found = sweep_results(cfg, cfg.analysis.sweep or "n_la_grid", overrides)
    missing = [k for k in SENSITIVITY_ROWS if k not in found.value.rows]
    if missing:
        raise UserError(f"sweep {found.value.name}: its rows {found.value.rows} lack {missing}; "
                        "sensitivity needs a sweep over finetune.n_keyframes and finetune.chunk_len")
    return found


def run(cfg: DictConfig, results: SweepResults, out: Path) -> Written:
    long = results.long.rename(columns=SENSITIVITY_ROWS)
    figure = plot_sensitivity(long.assign(success=long["successes"] / long["n"]), out)
    data = pd.read_csv(figure.csv)
    average = data[data["suite"] == "Average"]
    return Written([figure.png, figure.csv], {"best_average_success": float(average["success"].max())})
