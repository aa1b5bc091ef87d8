"""The W&B panels both the workspace and the report show, named by the metrics the runs log.

Every panel reads names the stages really log (the dashboard test checks each one against a
smoke sweep's run files): ``success/<suite>`` with ``ci_low/<suite>`` and ``ci_high/<suite>``
from eval, ``curve/*`` from fine-tuning, each training stage's loss terms, the throughput and
peak memory of the training loop, and the media logged by eval (rollouts) and ``cowvla analyze``.
"""

from __future__ import annotations

import wandb_workspaces.reports.v2 as wr

from cowvla.dashboards.group_runs import GroupRuns

SUCCESS = "success/average"
EFFICIENCY = ("tokens_per_s", "samples_per_s", "peak_memory_gb")
CURVE = ("curve/success", "curve/ci_low", "curve/ci_high")
NOT_LOSS_TERMS = {"lr", *EFFICIENCY}  # logged every step by the loop, but shown with efficiency


def legend(group: GroupRuns) -> str:
    """Each bar or point labelled by the config keys that tell the table's rows apart."""
    return " ".join(f"{key}=${{config:{key}}}" for key in group.row_keys)


def interval_bars(group: GroupRuns) -> list:
    """One bar chart per suite and the average: the rate between its Wilson bounds, per variant."""
    return [wr.BarPlot(title=f"success: {suite} [95% interval]", orientation="v", legend_template=legend(group),
                       metrics=[f"ci_low/{suite}", f"success/{suite}", f"ci_high/{suite}"])
            for suite in [*group.suites, "average"]]


def numeric_row_keys(group: GroupRuns) -> list[str]:
    values = [group.row_label(run) for run in group.of_stage("eval")]
    return [k for k in group.row_keys
            if values and all(isinstance(v[k], (int, float)) and not isinstance(v[k], bool) for v in values)]


def grid_panels(group: GroupRuns) -> list:
    """Two swept numbers (the λ1 × λ2 grid of Table 4, N × l_a): parallel coordinates and a heat map."""
    keys = numeric_row_keys(group)
    if len(keys) < 2:
        return []
    columns = [wr.ParallelCoordinatesPlotColumn(metric=wr.Config(k)) for k in keys]
    panels = [wr.ParallelCoordinatesPlot(title=f"{' x '.join(keys)} -> {SUCCESS}",
                                         columns=[*columns, wr.ParallelCoordinatesPlotColumn(metric=wr.SummaryMetric(SUCCESS))]),
              wr.ScatterPlot(title=f"{SUCCESS} over {keys[0]} x {keys[1]}", x=wr.Config(keys[0]), y=wr.Config(keys[1]),
                             z=wr.SummaryMetric(SUCCESS))]
    if group.sweep is not None and "optuna" in group.sweep:
        panels.append(wr.ParameterImportancePlot(with_respect_to=SUCCESS))
    return panels


def sensitivity_panels(group: GroupRuns) -> list:
    """Success against each swept number, the running mean drawn as a line (the N and l_a curves)."""
    return [wr.ScatterPlot(title=f"{SUCCESS} vs {key}", x=wr.Config(key), y=wr.SummaryMetric(SUCCESS), running_ymean=True)
            for key in numeric_row_keys(group)]


def curve_panels(group: GroupRuns) -> list:
    """Closed-loop success while fine-tuning (``curve/*``), overall with its interval and per suite."""
    logged = group.stage_metrics("finetune")
    if CURVE[0] not in logged:
        return []
    return [wr.LinePlot(title="learning curve: closed-loop success [95% interval]", y=list(CURVE), legend_template=legend(group)),
            wr.LinePlot(title="learning curve per suite", y=[f"curve/success/{s}" for s in group.suites], legend_template=legend(group))]


def loss_terms(group: GroupRuns, stage: str) -> list[str]:
    """What a training stage logs per step besides the learning rate, throughput and curve points."""
    return [k for k in group.stage_metrics(stage) if k not in NOT_LOSS_TERMS and not k.startswith("curve/")]


def training_stages(group: GroupRuns) -> list[str]:
    return [stage for stage in group.stages if "loss" in group.stage_metrics(stage)]


def loss_panels(group: GroupRuns, stage: str) -> list:
    return [wr.LinePlot(title=f"{stage}: {term}", y=[term]) for term in loss_terms(group, stage)]


def efficiency_panels(group: GroupRuns) -> list:
    """Fig. 6's ingredients: training throughput and peak memory per variant, beside its success."""
    label = legend(group)
    return [*(wr.BarPlot(title=f"{metric} (training stages)", metrics=[metric], orientation="v", legend_template="${run:displayName}")
              for metric in EFFICIENCY),
            wr.ScatterPlot(title="peak memory vs throughput", x=wr.SummaryMetric("tokens_per_s"), y=wr.SummaryMetric("peak_memory_gb")),
            wr.BarPlot(title=f"{SUCCESS} (eval)", metrics=[SUCCESS], orientation="v", legend_template=label)]


def rollout_keys(group: GroupRuns) -> list[str]:
    return group.media_names("eval")


def figure_keys(group: GroupRuns) -> list[str]:
    return group.media_names("analyze")


def media_panels(group: GroupRuns) -> list:
    panels = []
    if rollout_keys(group):
        panels.append(wr.MediaBrowser(title="rollout videos", media_keys=rollout_keys(group), num_columns=4))
    if figure_keys(group):
        panels.append(wr.MediaBrowser(title="analysis figures", media_keys=figure_keys(group), num_columns=2))
    return panels


def table_name(group: GroupRuns) -> str | None:
    """The sweep's paper-shaped table, logged as a W&B table by its ``sweep`` run, if there is one."""
    name = f"{group.name}_table"
    return name if any(name in group.tables[run] for run in group.of_stage("sweep")) else None


def table_panels(group: GroupRuns) -> list:
    name = table_name(group)
    summary = [wr.WeavePanelSummaryTable(table_name=name)] if name else []
    return [*summary, *interval_bars(group)]
