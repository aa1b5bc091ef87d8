"""One self-contained HTML page per group, for readers without W&B.

Everything is inside the file (figures as PNG data URIs, videos as MP4 data URIs): the results
table with Wilson intervals, the learning curves, every training stage's losses, the efficiency
chart, the analysis figures logged in the group, a few rollout videos, and each run's config
and code version. Read from the local run files only.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from omegaconf import OmegaConf

from cowvla.dashboards import panels
from cowvla.dashboards.group_runs import GroupRuns

MAX_VIDEOS = 4
STYLE = """body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:center}
th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee;margin:4px}video{margin:4px;image-rendering:pixelated}
pre{background:#f7f7f7;padding:8px;max-height:300px;overflow:auto;font-size:12px}.note{color:#666}"""


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode()}"


def _png(fig: Figure) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    return _data_uri(buffer.getvalue(), "image/png")


def _figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _img(uri: str, alt: str) -> str:
    return f'<figure><img src="{uri}" alt="{html.escape(alt)}"><figcaption>{html.escape(alt)}</figcaption></figure>'


def _label(group: GroupRuns, run: str) -> str:
    return " ".join(f"{k}={v}" for k, v in group.row_label(run).items())


def _history(group: GroupRuns, run: str) -> list[dict]:
    path = Path(group.runs.set_index("run_id").at[run, "dir"]) / "metrics.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def results_table(group: GroupRuns) -> str:
    suites = [*group.suites, "average"]
    head = "".join(f"<th>{html.escape(k)}</th>" for k in group.row_keys) + "".join(f"<th>{s}</th>" for s in suites)
    rows = []
    for run in group.of_stage("eval"):
        summary = group.summary[run]
        cells = "".join(f"<td>{html.escape(str(v))}</td>" for v in group.row_label(run).values())
        for s in suites:
            rate = summary.get(f"success/{s}")
            cells += (f"<td>{rate:.3f} [{summary[f'ci_low/{s}']:.2f}, {summary[f'ci_high/{s}']:.2f}]</td>"
                      if rate is not None else "<td>–</td>")
        rows.append(f'<tr class="result">{cells}</tr>')
    return f'<table id="results"><tr>{head}</tr>{"".join(rows)}</table>'


def learning_curves(group: GroupRuns) -> str:
    runs = [r for r in group.of_stage("finetune") if panels.CURVE[0] in group.history[r]]
    if not runs:
        return '<p class="note">No learning-curve points (finetune.curve_every=0).</p>'
    fig = _figure(6, 3.5)
    ax = fig.add_subplot()
    for run in runs:
        points = [row for row in _history(group, run) if panels.CURVE[0] in row]
        steps = [row["step"] for row in points]
        line, = ax.plot(steps, [row[panels.CURVE[0]] for row in points], marker="o", label=_label(group, run))
        ax.fill_between(steps, [row[panels.CURVE[1]] for row in points], [row[panels.CURVE[2]] for row in points],
                        color=line.get_color(), alpha=0.2)
    ax.set(xlabel="fine-tuning step", ylabel="closed-loop success", ylim=(0, 1))
    ax.legend(fontsize=7)
    return _img(_png(fig), "learning curves: closed-loop success with 95% intervals")


def loss_figures(group: GroupRuns) -> str:
    out = []
    for stage in panels.training_stages(group):
        terms = panels.loss_terms(group, stage)
        fig = _figure(min(3 * len(terms), 12), 2.6)
        axes = fig.subplots(1, len(terms), squeeze=False)[0]
        for run in group.of_stage(stage):
            rows = _history(group, run)
            for ax, term in zip(axes, terms):
                points = [(row["step"], row[term]) for row in rows if isinstance(row.get(term), (int, float))]
                if points:
                    ax.plot(*zip(*points), label=_label(group, run))
        for ax, term in zip(axes, terms):
            ax.set_title(term, fontsize=8)
            ax.tick_params(labelsize=7)
        out.append(_img(_png(fig), f"{stage}: loss terms per step"))
    return "".join(out)


def efficiency_chart(group: GroupRuns) -> str:
    runs = [r for stage in panels.training_stages(group) for r in group.of_stage(stage)
            if "samples_per_s" in group.summary[r] and "peak_memory_gb" in group.summary[r]]
    if not runs:
        return ""
    fig = _figure(8, 3)
    speed, memory = fig.subplots(1, 2)
    names = [f"{group.runs.set_index('run_id').at[r, 'stage']}\n{_label(group, r)}" for r in runs]
    speed.barh(names, [group.summary[r]["samples_per_s"] for r in runs])
    memory.barh(names, [group.summary[r]["peak_memory_gb"] for r in runs])
    speed.set(xlabel="training samples / s")
    memory.set(xlabel="peak memory (GB)")
    memory.set_yticks([])
    for ax in (speed, memory):
        ax.tick_params(labelsize=7)
    return _img(_png(fig), "efficiency: throughput and peak memory of each training run")


def analysis_figures(group: GroupRuns, extra: list[Path]) -> str:
    figures = [(name, path) for r in group.of_stage("analyze") for name, path in group.media[r]
               if path.suffix == ".png" and path.is_file()]
    figures += [(path.stem, path) for path in extra]
    if not figures:
        return '<p class="note">No analysis figures in this group (run cowvla analyze WHAT experiment=GROUP).</p>'
    return "".join(_img(_data_uri(path.read_bytes(), "image/png"), name) for name, path in figures)


def rollout_videos(group: GroupRuns) -> str:
    videos = [(name, path) for r in group.of_stage("eval") for name, path in group.media[r]
              if path.suffix == ".mp4" and path.is_file()][:MAX_VIDEOS]
    return "".join(f'<figure><video controls loop width="192" src="{_data_uri(path.read_bytes(), "video/mp4")}"></video>'
                   f"<figcaption>{html.escape(name)}</figcaption></figure>" for name, path in videos) or \
        '<p class="note">No rollout videos (eval.n_videos=0).</p>'


def run_details(group: GroupRuns) -> str:
    out = []
    for run, stage, code in zip(group.runs["run_id"], group.runs["stage"], group.runs.get("code", [None] * len(group.runs))):
        code = code if isinstance(code, dict) else {}
        version = (f"cowvla {code.get('package', '?')}, commit {code.get('git_commit') or 'unknown'}"
                   + (" (dirty)" if code.get("git_dirty") else ""))
        out.append(f'<details class="run"><summary>{html.escape(run)} — {stage} — {html.escape(version)}</summary>'
                   f"<pre>{html.escape(OmegaConf.to_yaml(group.configs[run]))}</pre></details>")
    return "".join(out)


def render(group: GroupRuns, extra_figures: list[Path]) -> str:
    title = f"cowvla report: {group.name}"
    description = group.sweep.get("description", "") if group.sweep is not None else f"experiment {group.name}"
    sections = [("Results: success per suite [95% Wilson interval]", results_table(group)),
                ("Learning curves", learning_curves(group)), ("Losses by stage", loss_figures(group)),
                ("Efficiency", efficiency_chart(group)), ("Analysis figures", analysis_figures(group, extra_figures)),
                ("Rollout videos", rollout_videos(group)), ("Runs: config and code version", run_details(group))]
    body = "".join(f"<h2>{html.escape(heading)}</h2>{content}" for heading, content in sections if content)
    return (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1><p>{html.escape(description)}</p>"
            f"{body}</body></html>")


def write_report(group: GroupRuns, out_dir: Path, extra_figures: list[Path]) -> Path:
    """``out_dir/<group>.html``, replaced whole (a temporary file renamed), never half-written."""
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{group.name}.html"
    temporary = path.with_suffix(".html.tmp")
    temporary.write_text(render(group, extra_figures))
    os.replace(temporary, path)
    return path
