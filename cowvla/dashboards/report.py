"""The W&B report of a finished sweep: its table, figures, run set and the config differences.

The run sets name no entity or project until pushed (`cowvla.dashboards.definitions.push`
fills them in), so the report builds and serialises without a W&B login.
"""

from __future__ import annotations

import wandb_workspaces.reports.v2 as wr
from wandb_workspaces import expr
from omegaconf import OmegaConf

from cowvla.dashboards import panels
from cowvla.dashboards.group_runs import GroupRuns


def _flat(cfg) -> dict[str, object]:
    out: dict[str, object] = {}

    def walk(node, prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                out[f"{prefix}{key}"] = value

    walk(OmegaConf.to_container(cfg, resolve=False), "")
    return out


def config_differences(group: GroupRuns) -> list[tuple[str, list[object]]]:
    """(key, value per eval run) for every config key on which the group's eval runs differ."""
    flat = [_flat(group.configs[run]) for run in group.of_stage("eval")]
    keys = sorted({k for f in flat for k in f})
    return [(k, [f.get(k) for f in flat]) for k in keys if len({repr(f.get(k)) for f in flat}) > 1]


def differences_markdown(group: GroupRuns) -> str:
    runs = group.of_stage("eval")
    rows = config_differences(group)
    if not rows:
        return "The eval runs share one config."
    lines = ["| key | " + " | ".join(runs) + " |", "|---" * (len(runs) + 1) + "|"]
    lines += [f"| `{key}` | " + " | ".join(f"`{v}`" for v in values) + " |" for key, values in rows]
    return "\n".join(lines)


def _grid(group: GroupRuns, name: str, job_types: list[str], items: list) -> wr.PanelGrid:
    filters = [expr.Metric("Group") == group.name, expr.Metric("JobType").isin(job_types)]
    return wr.PanelGrid(runsets=[wr.Runset(name=name, filters=filters)], panels=items)


def build_report(group: GroupRuns, entity: str, project: str, table_markdown: str | None) -> wr.Report:
    description = group.sweep.get("description", "") if group.sweep is not None else f"experiment {group.name}"
    blocks: list = [wr.H1(f"{group.name}: results"), wr.P(description)]
    if table_markdown:
        blocks.append(wr.MarkdownBlock(text=table_markdown))
    blocks.append(_grid(group, "eval runs", ["eval", "sweep"], panels.table_panels(group) + panels.grid_panels(group)))
    if panels.curve_panels(group):
        blocks += [wr.H2("Learning curves"), _grid(group, "fine-tuning runs", ["finetune"], panels.curve_panels(group))]
    for stage in panels.training_stages(group):
        blocks += [wr.H2(f"Losses: {stage}"), _grid(group, f"{stage} runs", [stage], panels.loss_panels(group, stage))]
    blocks += [wr.H2("Efficiency"), _grid(group, "training and eval runs", group.stages, panels.efficiency_panels(group))]
    if panels.media_panels(group):
        blocks += [wr.H2("Figures and rollouts"), _grid(group, "eval and analysis runs", ["eval", "analyze"], panels.media_panels(group))]
    blocks += [wr.H2("Run set and config differences"), wr.MarkdownBlock(text=differences_markdown(group)),
               _grid(group, "all runs", group.stages, [wr.RunComparer(diff_only="split")])]
    return wr.Report(entity=entity, project=project, title=f"cowvla {group.name}", description=description,
                     blocks=blocks)
