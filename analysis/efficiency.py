"""Pre-training efficiency versus task success, one bubble per variant.

Reproduces Fig. 6 (`fig:efficiency_tradeoff_groups`): x = pre-training throughput, y = success
rate, bubble area ∝ training-time peak GPU memory; blue world-model baselines, orange
latent-action baselines, green ours. `pareto_front` (variants no other variant beats on both
speed and success) goes beyond the paper, which states the trade-off in words.

Speed and memory come from a `cowvla bench train` result when there is one (``analysis.bench``,
else the latest finished bench run): every variant's pre-training step measured side by side in
one process. Success is the latest checkpoint evaluation of the same ablation and preset. Without
a bench, each ablation's own latest pre-training run and an evaluation of its chain are used
(their throughput was measured while they trained, but not side by side). ``source`` in the CSV
says which.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

import json

from ._figure import FigureFiles, new_figure, save_figure
from .base import Found, Written
from .sources import ablation_figures, finished_runs, latest_run_artifact, pretrain_of_eval
from cowvla.errors import UserError
from cowvla.stages.pipeline import runs_root, store_for
from cowvla.training.throughput import BENCH_FILE


FAMILY_COLORS = {"world model": "tab:blue", "latent action": "tab:orange", "ours": "tab:green"}
THROUGHPUT_COLUMNS = ("tokens_per_s", "samples_per_s")


def throughput_column(df: pd.DataFrame) -> str:
    """The throughput column present in ``df`` (``tokens_per_s`` preferred)."""
    for column in THROUGHPUT_COLUMNS:
        if column in df.columns:
            return column
    raise ValueError(f"need one of {THROUGHPUT_COLUMNS} among the columns, got {list(df.columns)}")


def pareto_front(df: pd.DataFrame, x: str, y: str) -> pd.Series:
    """Boolean per row: no other row is at least as good on both ``x`` and ``y`` and better on one."""
    xs, ys = df[x].to_numpy(float), df[y].to_numpy(float)
    dominated = ((xs[None] >= xs[:, None]) & (ys[None] >= ys[:, None]) & ((xs[None] > xs[:, None]) | (ys[None] > ys[:, None]))).any(axis=1)
    return pd.Series(~dominated, index=df.index, name="pareto")


def plot_efficiency(df: pd.DataFrame, out_dir: str | Path, max_bubble: float = 1500.0, stem: str = "efficiency") -> FigureFiles:
    """Bubble chart of ``df`` (columns variant, family, tokens_per_s | samples_per_s, success, peak_mem_gb).

    ``max_bubble`` is the marker area (points²) of the most memory-hungry variant; areas scale
    linearly with memory so that a bubble twice as large uses twice the memory.
    """
    unknown = set(df["family"]) - set(FAMILY_COLORS)
    if unknown:
        raise ValueError(f"unknown families {sorted(unknown)}; expected {list(FAMILY_COLORS)}")
    x = throughput_column(df)
    data = df[["variant", "family", x, "success", "peak_mem_gb"]].copy()
    data["bubble_area"] = max_bubble * data["peak_mem_gb"] / data["peak_mem_gb"].max()
    data["pareto"] = pareto_front(data, x, "success")
    fig = new_figure(6.0, 4.5)
    ax = fig.subplots()
    for family, color in FAMILY_COLORS.items():
        part = data[data["family"] == family]
        if len(part):
            ax.scatter(part[x], part["success"], s=part["bubble_area"], color=color, alpha=0.55, edgecolors="k", label=family)
    for row in data.itertuples():
        ax.annotate(f"{row.variant}\n{row.peak_mem_gb:.1f} GB", (getattr(row, x), row.success), fontsize=7, ha="center", va="center")
    # leave room for the largest bubbles at the edges of the data range
    for lo, hi, setter in ((data[x].min(), data[x].max(), ax.set_xlim), (data["success"].min(), data["success"].max(), ax.set_ylim)):
        pad = 0.15 * (hi - lo) if hi > lo else 0.1 * max(abs(hi), 1e-3)
        setter(lo - pad, hi + pad)
    ax.set_xlabel(x.replace("_per_s", " / s"))
    ax.set_ylabel("success rate")
    legend = fig.legend(loc="outside lower center", ncols=len(FAMILY_COLORS), fontsize=8)
    for handle in legend.legend_handles:  # legend markers show colour, not memory
        handle.set_sizes([60.0])
    ax.grid(alpha=0.3)
    return save_figure(fig, data, out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'pre-training throughput vs success, bubble = peak memory (Fig. 6)'


def find(cfg: DictConfig, overrides: list[str]) -> Found:
    """One row per ablation: pre-training speed and memory (bench or run) and checkpoint success."""
    families = {name: figures.family for name, figures in ablation_figures().items() if figures.family}
    ablations = list(cfg.analysis.ablations or families)
    unknown = [a for a in ablations if a not in families]
    if unknown:
        raise UserError(f"analysis.ablations: {unknown[0]!r} has no place in Fig. 6 (wo_la has no pre-training to "
                        f"time); expected some of {', '.join(families)}")
    bench_path = _bench_file(cfg)
    if bench_path is not None:
        return _from_bench(cfg, bench_path, ablations, families)
    return _from_runs(cfg, ablations, families)


def _bench_file(cfg: DictConfig) -> Path | None:
    """``analysis.bench``, else the newest finished bench run's result; None when there is none."""
    if cfg.analysis.bench is not None:
        path = Path(cfg.analysis.bench)
        if not path.is_file():
            raise UserError(f"analysis.bench={path}: no such file; expected a {BENCH_FILE} that `cowvla bench train` wrote")
        return path
    benches = finished_runs(cfg, "bench")
    for _, run in benches.iloc[::-1].iterrows():
        if (Path(run["dir"]) / BENCH_FILE).is_file():
            return Path(run["dir"]) / BENCH_FILE
    return None


def _checkpoint_evals(cfg: DictConfig, ablation: str) -> list[pd.Series]:
    """Finished evaluation runs of a trained checkpoint of ``ablation``, newest first."""
    store, evals = store_for(cfg), finished_runs(cfg, "eval")
    found = []
    for _, run in evals[evals["ablation"] == ablation].iloc[::-1].iterrows():
        artifact = store.get("eval", run["key"])
        if artifact is not None and artifact.manifest["config"]["eval"]["policy"] == "checkpoint":
            found.append((run, artifact))
    return found


def _from_bench(cfg: DictConfig, path: Path, ablations: list[str], families: dict) -> Found:
    bench = json.loads(path.read_text())
    pretrain = {r["variant"]: r for r in bench["rows"] if r["stage"] == "pretrain"}
    # CUDA peak allocation is the paper's "peak GPU memory"; peak RSS on CPU also holds the data
    # the process loaded, so there the training working set (peak minus RSS before the steps) is used.
    memory = "peak_memory_gb" if bench["device"].startswith("cuda") else "step_memory_gb"
    rows, notes = [], []
    for name in ablations:
        if name not in pretrain:
            notes.append(f"{name}: not in the bench {path}; skipped")
            continue
        evals = [(run, a) for run, a in _checkpoint_evals(cfg, name) if run.get("preset") == bench["preset"]]
        if not evals:
            notes.append(f"{name}: no finished checkpoint eval run at preset {bench['preset']}; skipped")
            continue
        ev_run = evals[0][0]
        row = pretrain[name]
        rows.append(dict(variant=name, family=families[name], tokens_per_s=row["tokens_per_s"],
                         samples_per_s=row["samples_per_s"], success=ev_run.get("summary.success/average"),
                         peak_mem_gb=row[memory], mfu=row["mfu"], source=f"bench {path}", eval_run=ev_run["run_id"]))
    if not rows:
        raise UserError(f"no ablation of the bench {path} has a finished checkpoint eval run at preset "
                        f"{bench['preset']} under {runs_root(cfg)}; run `cowvla train +ablation=NAME` first")
    return Found(pd.DataFrame(rows), {"bench": str(path), "runs": str(runs_root(cfg))}, notes)


def _from_runs(cfg: DictConfig, ablations: list[str], families: dict) -> Found:
    """Per ablation, the latest pretrain run and the latest checkpoint eval run of a chain built on it."""
    pretrains = finished_runs(cfg, "pretrain")
    rows, notes = [], []
    for name in ablations:
        found = latest_run_artifact(cfg, pretrains, "pretrain", name)
        if found is None:
            notes.append(f"{name}: no finished pretrain run; skipped")
            continue
        pre_run, pretrain = found
        ev_run = next((run for run, artifact in _checkpoint_evals(cfg, name)
                       if pretrain_of_eval(artifact) == pretrain.key), None)
        if ev_run is None:
            notes.append(f"{name}: no finished checkpoint eval run of a chain on pretrain {pretrain.key}; skipped")
            continue
        rows.append(dict(variant=name, family=families[name], tokens_per_s=pre_run.get("summary.tokens_per_s"),
                         samples_per_s=pre_run.get("summary.samples_per_s"), success=ev_run.get("summary.success/average"),
                         peak_mem_gb=pre_run.get("summary.peak_memory_gb"), source=f"run {pre_run['run_id']}",
                         eval_run=ev_run["run_id"]))
    if not rows:
        raise UserError(f"no ablation has both a finished pretrain run and a checkpoint eval run under {runs_root(cfg)}; "
                        "run `cowvla train +ablation=NAME` first")
    return Found(pd.DataFrame(rows), {"runs": str(runs_root(cfg))}, notes)


def run(cfg: DictConfig, runs: pd.DataFrame, out: Path) -> Written:
    figure = plot_efficiency(runs, out)
    sources = out / "efficiency_runs.csv"
    runs.to_csv(sources, index=False)
    metrics = {f"{k}/{r.variant}": float(getattr(r, k)) for r in runs.itertuples() for k in ("tokens_per_s", "success")}
    return Written([figure.png, figure.csv, sources], metrics)
