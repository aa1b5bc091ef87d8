"""Success-rate tables shaped like the paper's, with Wilson 95 % intervals in every cell.

Reproduces the layout of Tables 3–6 (`tab:ablation_libero`, `tab:ablation_libero_loss_weight`,
`tab:vae_recon_video`'s simulation half, `tab:chain_of_world_ablation`): one row per variant
(or per key tuple such as (λ1, λ2)), one column per suite plus Average, the best value of each
column in bold. Beyond the paper, which prints bare rates, each cell carries its interval,
``0.947 [0.91, 0.97]``, so that differences within the noise of a few hundred episodes show.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from math import sqrt
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from .base import Found, Written
from .sources import SweepResults, sweep_results
from cowvla.errors import UserError
from cowvla.paths import sweep_names


AVERAGE = "Average"
MISSING = "–"
Z95 = 1.96  # the normal quantile of every 95 % interval here


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial rate; stays inside [0, 1] even at 0 or n successes."""
    if n <= 0 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n and n > 0, got successes={successes}, n={n}")
    p = successes / n
    denom = 1 + z**2 / n
    center = (p + z**2 / (2 * n)) / denom
    half = z * sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    return max(0.0, center - half), min(1.0, center + half)


@dataclass
class SuccessTable:
    """Rates and interval bounds, rows aligned with ``keys``.

    Parameters:
        keys: one row per table row, holding the row-key columns (e.g. variant, or λ1 and λ2).
        rate: success rate per row × column (suites, then ``Average``); NaN where not run.
        low: lower Wilson bound, same shape as ``rate``.
        high: upper Wilson bound, same shape as ``rate``.
    """

    keys: pd.DataFrame
    rate: pd.DataFrame
    low: pd.DataFrame
    high: pd.DataFrame

    @property
    def columns(self) -> list[str]:
        return list(self.rate.columns)


def success_table(long: pd.DataFrame, row_keys: Sequence[str] = ("variant",), suites: Sequence[str] | None = None) -> SuccessTable:
    """Long results (row keys, suite, successes, n) → a `SuccessTable`.

    Repeated (keys, suite) rows, e.g. seeds, are pooled. Rows keep their first-appearance order;
    suites keep ``suites`` order (default: first appearance). ``Average`` pools the episodes of
    all suites, which equals the paper's mean of suite rates when every suite has the same
    number of episodes; it is left empty for a row that lacks a suite.
    """
    row_keys = list(row_keys)
    suites = list(suites) if suites is not None else list(pd.unique(long["suite"]))
    keys = long[row_keys].drop_duplicates().reset_index(drop=True)
    counts = long.groupby([*row_keys, "suite"], sort=False)[["successes", "n"]].sum()
    rate, low, high = (np.full((len(keys), len(suites) + 1), np.nan) for _ in range(3))
    for i, key in enumerate(keys.itertuples(index=False, name=None)):
        total = np.zeros(2)
        for j, suite in enumerate(suites):
            index = (*key, suite)
            if index not in counts.index:
                total[:] = np.nan
                continue
            s, n = counts.loc[index, ["successes", "n"]].to_numpy(float)
            rate[i, j], (low[i, j], high[i, j]) = s / n, wilson_interval(int(s), int(n))
            total += (s, n)
        if not np.isnan(total).any():
            rate[i, -1], (low[i, -1], high[i, -1]) = total[0] / total[1], wilson_interval(int(total[0]), int(total[1]))
    rate, low, high = (pd.DataFrame(v, columns=[*suites, AVERAGE]) for v in (rate, low, high))
    return SuccessTable(keys, rate, low, high)


def best_mask(table: SuccessTable, digits: int = 3) -> pd.DataFrame:
    """True where a cell holds its column's best rate as printed (ties are all best)."""
    shown = table.rate.round(digits)
    return shown.eq(shown.max(axis=0)) & shown.notna()


def _cells(table: SuccessTable, bold: str, digits: int, ci_digits: int) -> pd.DataFrame:
    """Formatted cells; ``bold`` is a format string such as ``"**{}**"`` applied to best rates."""
    best = best_mask(table, digits)
    out = pd.DataFrame(index=table.rate.index, columns=table.columns, dtype=object)
    for column in table.columns:
        for i in table.rate.index:
            r = table.rate.at[i, column]
            if np.isnan(r):
                out.at[i, column] = MISSING
                continue
            value = f"{r:.{digits}f}"
            value = bold.format(value) if best.at[i, column] else value
            out.at[i, column] = f"{value} [{table.low.at[i, column]:.{ci_digits}f}, {table.high.at[i, column]:.{ci_digits}f}]"
    return out


def format_cells(table: SuccessTable, digits: int = 3, ci_digits: int = 2) -> pd.DataFrame:
    """Key columns plus one ``"0.947 [0.91, 0.97]"`` string per cell, without markup."""
    return pd.concat([table.keys.astype(str), _cells(table, "{}", digits, ci_digits)], axis=1)


def _markdown_keys(keys: pd.DataFrame) -> pd.DataFrame:
    """Row-key cells as text, column by column (integer keys stay integers); a bare | would split the cell."""
    return keys.astype(str).map(lambda v: v.replace("|", r"\|"))


def _markdown_lines(header: Sequence[str], key_count: int, rows) -> str:
    """``header``, then the alignment row (keys left, values centred), then ``rows`` as Markdown."""
    align = ["---"] * key_count + [":---:"] * (len(header) - key_count)
    return "\n".join("| " + " | ".join(str(v) for v in line) + " |" for line in [header, align, *rows]) + "\n"


def to_markdown(table: SuccessTable, digits: int = 3, ci_digits: int = 2, headers: Mapping[str, str] | None = None) -> str:
    """A GitHub-flavoured Markdown table, best rate per column in ``**bold**``."""
    headers = dict(headers or {})
    names = [headers.get(c, c) for c in [*table.keys.columns, *table.columns]]
    cells = pd.concat([_markdown_keys(table.keys), _cells(table, "**{}**", digits, ci_digits)], axis=1)
    return _markdown_lines(names, len(table.keys.columns), cells.itertuples(index=False, name=None))


_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                  "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def latex_escape(text: str) -> str:
    return "".join(_LATEX_SPECIAL.get(ch, ch) for ch in text)


def to_latex(table: SuccessTable, digits: int = 3, ci_digits: int = 2, headers: Mapping[str, str] | None = None) -> str:
    """A booktabs ``tabular``, best rate per column in ``\\textbf``.

    ``headers`` maps column names to raw LaTeX (e.g. ``{"lambda1": r"$\\lambda_1$"}``); other
    names and all key values are escaped.
    """
    headers = dict(headers or {})
    head = [headers.get(c, latex_escape(c)) for c in [*table.keys.columns, *table.columns]]
    head[-1] = headers.get(AVERAGE, rf"\textbf{{{AVERAGE}}}")
    keys = table.keys.astype(str).map(latex_escape)
    cells = pd.concat([keys, _cells(table, r"\textbf{{{}}}", digits, ci_digits)], axis=1)
    spec = "l" * len(table.keys.columns) + "c" * len(table.columns)
    lines = [rf"\begin{{tabular}}{{{spec}}}", r"\toprule", " & ".join(head) + r" \\", r"\midrule"]
    lines += [" & ".join(row) + r" \\" for row in cells.itertuples(index=False, name=None)]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class TableFiles:
    """Paths written for one table."""

    csv: Path
    md: Path
    tex: Path


def write_table(
    table: SuccessTable,
    out_dir: str | Path,
    stem: str,
    digits: int = 3,
    ci_digits: int = 2,
    headers: Mapping[str, str] | None = None,
) -> TableFiles:
    """Write ``<stem>.csv`` (numbers: rate, low, high per column), ``.md`` and ``.tex``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = TableFiles(csv=out / f"{stem}.csv", md=out / f"{stem}.md", tex=out / f"{stem}.tex")
    numbers = [table.keys]
    for column in table.columns:
        numbers.append(pd.DataFrame({column: table.rate[column], f"{column}_low": table.low[column], f"{column}_high": table.high[column]}))
    pd.concat(numbers, axis=1).to_csv(files.csv, index=False)
    files.md.write_text(to_markdown(table, digits, ci_digits, headers))
    files.tex.write_text(to_latex(table, digits, ci_digits, headers))
    return files


# --- the measures that rank runs below full success ------------------------------------

MEASURES = {"progress": "progress", "grasp": "grasp", "distance": "final distance"}


def _pooled_mean(group: pd.DataFrame, name: str) -> tuple[float, float, float]:
    """The episode-weighted mean of per-suite (or per-seed) means and its normal 95 % interval,
    each part's standard error read back from its own interval (stratified: parts are independent);
    clipped to what the measure can take (progress a fraction, distance not negative)."""
    part = group[group[f"{name}_n"] > 0]
    if part.empty:
        return np.nan, np.nan, np.nan
    n = part[f"{name}_n"].to_numpy(float)
    mean = part[name].to_numpy(float)
    # The summary clips progress intervals to [0, 1]: the unclipped side gives the half-width.
    half = np.maximum(mean - part[f"{name}_low"].to_numpy(float), part[f"{name}_high"].to_numpy(float) - mean)
    pooled = float((n * mean).sum() / n.sum())
    se = float(np.sqrt(((n * half / Z95) ** 2).sum()) / n.sum())
    high = pooled + Z95 * se
    return pooled, max(0.0, pooled - Z95 * se), min(1.0, high) if name == "progress" else high


def measures_table(long: pd.DataFrame, row_keys: Sequence[str]) -> pd.DataFrame:
    """Per row: average subgoal progress, correct-object grasp rate and final distance of the
    target to its region, each with its 95 % interval, over every suite and seed of the row.

    ``long`` is `cowvla.config.sweeps.results_table`'s frame. Grasps pool their counts (Wilson);
    progress and distance pool the suites' means weighted by episodes. Columns: the row keys,
    then ``M``, ``M_low``, ``M_high`` for each of `MEASURES`; NaN where a row has none."""
    row_keys = list(row_keys)
    records = []
    for key, group in long.groupby(row_keys, sort=False, dropna=False):
        record = dict(zip(row_keys, key if isinstance(key, tuple) else (key,)))
        for name in ("progress", "distance"):
            record[name], record[f"{name}_low"], record[f"{name}_high"] = _pooled_mean(group, name)
        s, n = int(group["grasp_successes"].sum()), int(group["grasp_n"].sum())
        record["grasp"], (record["grasp_low"], record["grasp_high"]) = (s / n, wilson_interval(s, n)) if n else (np.nan, (np.nan, np.nan))
        records.append(record)
    return pd.DataFrame(records, columns=[*row_keys, *(f"{m}{end}" for m in MEASURES for end in ("", "_low", "_high"))])


def measures_markdown(table: pd.DataFrame, row_keys: Sequence[str], digits: int = 3, ci_digits: int = 2) -> str:
    """The measures table as Markdown, ``0.367 [0.34, 0.40]`` per cell, ``–`` where a row has none."""
    row_keys = list(row_keys)
    keys = _markdown_keys(table[row_keys])
    rows = []
    for i in table.index:
        cells = keys.loc[i].tolist()
        for m in MEASURES:
            r = table.at[i, m]
            cells.append(MISSING if np.isnan(r) else
                         f"{r:.{digits}f} [{table.at[i, f'{m}_low']:.{ci_digits}f}, {table.at[i, f'{m}_high']:.{ci_digits}f}]")
        rows.append(cells)
    return _markdown_lines([*row_keys, *MEASURES.values()], len(row_keys), rows)


def write_measures(long: pd.DataFrame, row_keys: Sequence[str], out_dir: str | Path, stem: str) -> tuple[Path, Path]:
    """Write ``<stem>_measures.csv`` (numbers) and ``<stem>_measures.md``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = measures_table(long, row_keys)
    csv, md = out / f"{stem}_measures.csv", out / f"{stem}_measures.md"
    table.to_csv(csv, index=False)
    md.write_text(measures_markdown(table, row_keys))
    return csv, md


# --- the spread between seeds ----------------------------------------------------------

def seed_spread_table(long: pd.DataFrame, row_keys: Sequence[str]) -> pd.DataFrame:
    """Per row run under two or more seeds: each seed's average success (episodes pooled over
    its suites), and the mean, sample standard deviation and range of those averages.

    The pooled interval of `success_table` counts every episode as independent, so it says how
    well the episodes pin down *these* runs; the spread says how far a rerun with another seed
    lands. Columns: the row keys, ``seeds`` (as ``0,1,2``), ``rates`` (same order), ``episodes``
    (per seed, same order), ``mean``, ``std``, ``min``, ``max``; rows with one seed are left out."""
    row_keys = list(row_keys)
    if "seed" in row_keys:
        raise ValueError("seed is a row key: each row has one seed, there is no spread to take")
    per_seed = long.groupby([*row_keys, "seed"], sort=False, dropna=False)[["successes", "n"]].sum().reset_index()
    records = []
    for key, group in per_seed.groupby(row_keys, sort=False, dropna=False):
        if len(group) < 2:
            continue
        group = group.sort_values("seed")
        rates = (group["successes"] / group["n"]).to_numpy(float)
        record = dict(zip(row_keys, key if isinstance(key, tuple) else (key,)))
        record.update(seeds=",".join(str(v) for v in group["seed"]), rates=",".join(f"{r:.4f}" for r in rates),
                      episodes=",".join(str(int(v)) for v in group["n"]), mean=float(rates.mean()),
                      std=float(rates.std(ddof=1)), min=float(rates.min()), max=float(rates.max()))
        records.append(record)
    return pd.DataFrame(records, columns=[*row_keys, "seeds", "rates", "episodes", "mean", "std", "min", "max"])


def seed_spread_markdown(table: pd.DataFrame, row_keys: Sequence[str], digits: int = 3) -> str:
    """The spread table as Markdown: ``seed: rate (episodes)`` per seed, then mean ± std and range."""
    row_keys = list(row_keys)
    keys = _markdown_keys(table[row_keys])
    rows = []
    for i in table.index:
        seeds = zip(table.at[i, "seeds"].split(","), table.at[i, "rates"].split(","), table.at[i, "episodes"].split(","))
        per_seed = ", ".join(f"{s}: {float(r):.{digits}f} ({n})" for s, r, n in seeds)
        rows.append([*keys.loc[i].tolist(), per_seed, f"{table.at[i, 'mean']:.{digits}f} ± {table.at[i, 'std']:.{digits}f}",
                     f"{table.at[i, 'min']:.{digits}f} – {table.at[i, 'max']:.{digits}f}"])
    return _markdown_lines([*row_keys, "seed: success (episodes)", "mean ± std over seeds", "range"], len(row_keys), rows)


def write_seed_spread(long: pd.DataFrame, row_keys: Sequence[str], out_dir: str | Path, stem: str) -> tuple[Path, Path] | None:
    """Write ``<stem>_seeds.csv`` and ``<stem>_seeds.md`` when some row ran under two or more
    seeds; return their paths, or None when no row did (and write nothing)."""
    if "seed" in row_keys:
        return None
    table = seed_spread_table(long, row_keys)
    if table.empty:
        return None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv, md = out / f"{stem}_seeds.csv", out / f"{stem}_seeds.md"
    table.to_csv(csv, index=False)
    md.write_text(seed_spread_markdown(table, row_keys))
    return csv, md


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'paper-shaped success table of a sweep, CSV/Markdown/LaTeX (Tables 3-6)'


def find(cfg: DictConfig, overrides: list[str]) -> Found:
    if cfg.analysis.sweep is None:
        raise UserError(f"tables: name a sweep with analysis.sweep=NAME, one of {', '.join(sweep_names())}")
    return sweep_results(cfg, cfg.analysis.sweep, overrides)


def run(cfg: DictConfig, results: SweepResults, out: Path) -> Written:
    table = success_table(results.long, row_keys=results.rows)
    files = write_table(table, out, results.name)
    measures = write_measures(results.long, results.rows, out, results.name)
    spread = write_seed_spread(results.long, results.rows, out, results.name) or ()
    metrics = {"rows": len(table.keys), "best_average": float(table.rate["Average"].max())}
    return Written([files.csv, files.md, files.tex, *measures, *spread], metrics)
