"""Dashboard definitions as JSON files: written offline, pushed to W&B later.

A file holds one workspace or report in the library's own wire model (`wandb_workspaces`'
``View`` / ``ReportViewspec``, what W&B stores), wrapped with what pushing needs:

    {"format": "cowvla-dashboard/1", "kind": "workspace" | "report", "group": ...,
     "entity": null | "...", "project": "...", "model": {...}}

A null entity is W&B's default entity of the credentials used at push time.
"""

from __future__ import annotations

import json
from pathlib import Path

import wandb_workspaces.reports.v2 as wr
import wandb_workspaces.workspaces as ws
from pydantic import ValidationError
from wandb_workspaces.reports.v2 import internal as report_model
from wandb_workspaces.workspaces import internal as workspace_model

from cowvla.artifacts import write_json_atomic
from cowvla.errors import UserError

FORMAT = "cowvla-dashboard/1"
KINDS = {"workspace": (ws.Workspace, workspace_model.View), "report": (wr.Report, report_model.ReportViewspec)}


def wire_model(view: ws.Workspace | wr.Report):
    return view._to_model()


def write_definition(path: Path, view: ws.Workspace | wr.Report, group: str, entity: str | None) -> Path:
    kind = "workspace" if isinstance(view, ws.Workspace) else "report"
    model = wire_model(view).model_dump(mode="json", by_alias=True, exclude_none=True)
    path.parent.mkdir(parents=True, exist_ok=True)  # an experiment's first definitions make its folder
    write_json_atomic(path, {"format": FORMAT, "kind": kind, "group": group, "entity": entity,
                             "project": view.project, "model": model})
    return path


def read_definition(path: Path) -> tuple[dict, ws.Workspace | wr.Report]:
    """The file's envelope and the workspace or report it holds; a bad file is a user error."""
    try:
        envelope = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise UserError(f"{path}: not a readable JSON file ({exc.__class__.__name__}); "
                        "expected a definition written by cowvla dashboard") from None
    if not isinstance(envelope, dict) or envelope.get("format") != FORMAT or envelope.get("kind") not in KINDS:
        raise UserError(f"{path}: expected a {FORMAT} file with kind workspace or report, as cowvla dashboard writes")
    view_class, model_class = KINDS[envelope["kind"]]
    try:
        view = view_class._from_model(model_class.model_validate(envelope["model"]))
    except (ValidationError, KeyError) as exc:
        raise UserError(f"{path}: key 'model' is not a valid W&B {envelope['kind']} ({str(exc).splitlines()[0]})") from None
    return envelope, view


def push(path: Path) -> str:
    """Save the definition to W&B (credentials as W&B reads them); returns its URL."""
    import wandb

    envelope, view = read_definition(path)
    try:
        entity = envelope["entity"] or wandb.Api().default_entity
    except wandb.errors.UsageError:
        raise UserError(f"{path}: no W&B credentials; run `wandb login` or set WANDB_API_KEY, then push again") from None
    view.entity, view.project = entity, envelope["project"]
    if isinstance(view, wr.Report):
        for block in view.blocks:
            for runset in getattr(block, "runsets", []):
                runset.entity, runset.project = entity, envelope["project"]
    view.save()
    return view.url
