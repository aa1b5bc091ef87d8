"""The W&B workspace of a group: one saved view per sweep kind, sections the paper's readers expect.

Sections, each present when the runs logged what it shows: the Table 3 view (the sweep's table
and success per suite between its interval bounds, per variant), the grid of two swept numbers
(Table 4's λ1 × λ2: parallel coordinates and a heat map) with the sensitivity lines (N, l_a),
the learning curves, every loss term by stage, efficiency (Fig. 6) and the media. The runs are
filtered by group, job type and tags.
"""

from __future__ import annotations

import wandb_workspaces.workspaces as ws

from cowvla.dashboards import panels
from cowvla.dashboards.group_runs import GroupRuns


def sweep_kind(group: GroupRuns) -> str:
    """What the group varies, which picks the view's name: optuna, grid, table or experiment."""
    if group.sweep is None:
        return "experiment"
    if "optuna" in group.sweep:
        return "optuna"
    return "grid" if len(panels.numeric_row_keys(group)) >= 2 else "table"


def run_filters(group: GroupRuns, job_types: list[str] | None = None, tags: list[str] | None = None) -> list:
    tags = tags or sorted({t for run_tags in group.runs["tags"] for t in run_tags})
    return [ws.Metric("Group") == group.name, ws.Metric("JobType").isin(job_types or group.stages),
            ws.Tags("tags").isin(tags)]


def build_workspace(group: GroupRuns, entity: str, project: str, job_types: list[str] | None = None,
                    tags: list[str] | None = None) -> ws.Workspace:
    sections = [("Results: success per suite [95% interval]", panels.table_panels(group)),
                ("Grid of the swept values", panels.grid_panels(group)),
                ("Sensitivity", panels.sensitivity_panels(group) if sweep_kind(group) == "grid" else []),
                ("Learning curves (curve/*)", panels.curve_panels(group)),
                *((f"Losses: {stage}", panels.loss_panels(group, stage)) for stage in panels.training_stages(group)),
                ("Efficiency: throughput and peak memory vs success", panels.efficiency_panels(group)),
                ("Rollout videos and analysis figures", panels.media_panels(group))]
    return ws.Workspace(
        entity=entity, project=project, name=f"{group.name} ({sweep_kind(group)})",
        sections=[ws.Section(name=title, panels=items, is_open=True) for title, items in sections if items],
        runset_settings=ws.RunsetSettings(filters=run_filters(group, job_types, tags),
                                          pinned_columns=[f"config:{k}" for k in group.row_keys] + [f"summary:{panels.SUCCESS}"]),
    )
