"""``cowvla dashboard`` and ``cowvla report`` on real runs, and their bad input.

Default tier: an experiment with no sweep (the expert and a random policy scored, as `cowvla
train` scores its baselines): its definitions are written, its rows name their policy, and a
moved output root keeps its report's media. Slow tier: one real two-run smoke sweep
(``lambda_grid --only 0,1``) and an efficiency analysis in its group; the W&B definitions must
name only metrics, media and tables that those runs' files hold, and round-trip through
wandb-workspaces' own model; the HTML reports of the sweep and of a smoke `cowvla train` are
opened in headless Chromium (the Debian package, `make system-deps`).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
import wandb_workspaces.reports.v2 as wr
from omegaconf import OmegaConf

from cowvla.cli import main
from cowvla.commands.dashboard import run as dashboard_command
from cowvla.commands.report import run as report_command
from cowvla.config.compose import compose
from cowvla.dashboards.definitions import read_definition, wire_model
from cowvla.dashboards.group_runs import load_group
from cowvla.dashboards.html_report import results_table
from cowvla.errors import UserError
from tests.conftest import SMOKE, run_cli

ONE_EPISODE = [*SMOKE, "eval.episodes_per_task=1"]


# --- bad input, fast --------------------------------------------------------------------------

@pytest.mark.parametrize("command", [dashboard_command, report_command])
def test_a_group_without_runs_is_a_user_error_and_writes_nothing(tmp_path, command):
    with pytest.raises(UserError, match="group 'nope': no finished runs under .* expected an experiment or sweep name"):
        command(["nope", f"paths.root={tmp_path}"])
    assert list(tmp_path.iterdir()) == []


def test_push_of_a_file_that_is_no_definition_names_the_file(tmp_path):
    junk = tmp_path / "workspace.json"
    junk.write_text(json.dumps({"kind": "workspace"}))
    with pytest.raises(UserError, match=re.escape(f"{junk}: expected a cowvla-dashboard/1 file")):
        dashboard_command(["--push", str(junk)])
    junk.write_text("{")
    with pytest.raises(UserError, match="not a readable JSON file"):
        dashboard_command(["--push", str(junk)])


# --- an experiment without a sweep --------------------------------------------------------------

@pytest.fixture(scope="module")
def plain_experiment(tmp_path_factory) -> Path:
    """Group ``default``: the scripted expert (one rollout video) and a random policy, evaluated."""
    root = tmp_path_factory.mktemp("experiment")
    for policy, videos in (("scripted", 1), ("random", 0)):
        assert main(["eval", f"policy={policy}", f"eval.n_videos={videos}", *ONE_EPISODE, f"paths.root={root}"]) == 0
    return root


def test_dashboard_of_an_experiment_without_a_sweep_writes_its_definitions(plain_experiment, capsys):
    assert dashboard_command(["default", f"paths.root={plain_experiment}", *ONE_EPISODE]) == 0
    out = plain_experiment / "dashboards" / "default"
    assert f"workspace: {out / 'default_workspace.json'}" in capsys.readouterr().out
    envelope, workspace = read_definition(out / "default_workspace.json")
    assert envelope["group"] == "default" and workspace.name == "default (experiment)"
    assert read_definition(out / "default_report.json")[0]["kind"] == "report"


def test_an_experiments_rows_name_their_policy(plain_experiment):
    group = load_group(compose([f"paths.root={plain_experiment}", *ONE_EPISODE]), "default")
    assert [group.row_label(run)["eval.policy"] for run in group.of_stage("eval")] == ["scripted", "random"]
    table = results_table(group)
    assert "<th>eval.policy</th>" in table and "<td>scripted</td>" in table and "<td>random</td>" in table


def test_a_moved_root_keeps_its_reports_media(plain_experiment, tmp_path, capsys):
    moved = tmp_path / "moved"
    shutil.copytree(plain_experiment, moved)
    group = load_group(compose([f"paths.root={moved}", *ONE_EPISODE]), "default")
    videos = [path for run in group.of_stage("eval") for _, path in group.media[run]]
    assert len(videos) == 1 and videos[0].is_file() and videos[0].is_relative_to(moved)
    assert report_command(["default", f"paths.root={moved}", *ONE_EPISODE]) == 0
    page = (moved / "reports" / "default.html").read_text()
    assert page.count('<video controls loop width="192" src="data:video/mp4;base64,') == 1


# --- a real smoke sweep, slow -----------------------------------------------------------------

@pytest.fixture(scope="module")
def smoke_sweep(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("dashboards")
    common = [*ONE_EPISODE, f"paths.root={root}"]
    swept = run_cli("sweep", "lambda_grid", "-m", "--only", "0,1", *common, timeout=600)
    assert swept.returncode == 0, swept.stdout[-3000:] + swept.stderr[-3000:]
    analysed = run_cli("analyze", "efficiency", "experiment=lambda_grid", "analysis.ablations=[motion_cot]", *common, timeout=300)
    assert analysed.returncode == 0, analysed.stderr[-3000:]
    return root


def _logged(root: Path) -> dict[str, set[str]]:
    """What the run files of the group hold: step and summary metrics, media, tables, config keys."""
    out = {"metrics": set(), "media": set(), "tables": set(), "config": set()}
    for run in (root / "runs").iterdir():
        if json.loads((run / "run.json").read_text())["group"] != "lambda_grid":
            continue
        for line in (run / "metrics.jsonl").read_text().splitlines():
            out["metrics"] |= set(json.loads(line))
        if (run / "summary.json").is_file():
            out["metrics"] |= set(json.loads((run / "summary.json").read_text()))
        if (run / "media.jsonl").is_file():
            out["media"] |= {json.loads(line)["name"] for line in (run / "media.jsonl").read_text().splitlines()}
        out["tables"] |= {p.stem for p in run.glob("*.csv")}
        config = OmegaConf.load(run / "config.yaml")
        out["config"] |= {k for k in ("finetune.lambda1", "finetune.lambda2") if OmegaConf.select(config, k) is not None}
    return out


def _names(panel) -> list[tuple[str, str]]:
    """(where, name) of every metric, config key, media key and table a panel reads."""
    found = []
    for field in ("metrics", "y", "x", "z", "columns", "media_keys", "table_name", "with_respect_to"):
        value = getattr(panel, field, None)
        for item in value if isinstance(value, list) else [value]:
            item = getattr(item, "metric", item)  # a parallel-coordinates column
            if item is None:
                continue
            if isinstance(item, wr.Config):
                found.append(("config", item.name))
            elif field == "media_keys":
                found.append(("media", item))
            elif field == "table_name":
                found.append(("tables", item))
            elif not (field == "x" and getattr(item, "name", item) == "Step"):  # a line plot's default x
                found.append(("metrics", getattr(item, "name", item)))
    return found


@pytest.mark.slow
def test_dashboard_definitions_name_what_the_smoke_runs_log_and_round_trip(smoke_sweep):
    result = run_cli("dashboard", "lambda_grid", f"paths.root={smoke_sweep}", *ONE_EPISODE, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    out = smoke_sweep / "sweeps" / "lambda_grid"
    envelope, workspace = read_definition(out / "lambda_grid_workspace.json")
    assert wire_model(workspace).model_dump(mode="json", by_alias=True, exclude_none=True) == envelope["model"]
    report_envelope, report = read_definition(out / "lambda_grid_report.json")
    assert wire_model(report).model_dump(mode="json", by_alias=True, exclude_none=True) == report_envelope["model"]

    sections = {s.name: s.panels for s in workspace.sections}
    kinds = {title: {type(p).__name__ for p in items} for title, items in sections.items()}
    assert {"WeavePanelSummaryTable", "BarPlot"} <= kinds["Results: success per suite [95% interval]"]
    assert {"ParallelCoordinatesPlot", "ScatterPlot"} <= kinds["Grid of the swept values"]
    assert kinds["Sensitivity"] == {"ScatterPlot"} and kinds["Learning curves (curve/*)"] == {"LinePlot"}
    assert {"Losses: vq", "Losses: lme", "Losses: pretrain", "Losses: finetune"} <= set(sections)
    assert {"BarPlot", "ScatterPlot"} <= kinds["Efficiency: throughput and peak memory vs success"]
    media = {p.title: p.media_keys for p in sections["Rollout videos and analysis figures"]}
    assert media["rollout videos"] and media["analysis figures"] == ["efficiency/efficiency"]
    assert re.search(r"Metric\(\"Group\"\) == 'lambda_grid'", workspace.runset_settings.filters)
    assert "JobType" in workspace.runset_settings.filters and "Tags" in workspace.runset_settings.filters

    logged = _logged(smoke_sweep)
    report_panels = [p for b in report.blocks if isinstance(b, wr.PanelGrid) for p in b.panels]
    read = {n for items in sections.values() for p in items for n in _names(p)} | {n for p in report_panels for n in _names(p)}
    assert ("metrics", "success/spatial") in read and ("metrics", "curve/success") in read
    assert ("metrics", "loss/visual_first_ce") in read and ("metrics", "peak_memory_gb") in read
    missing = sorted((where, name) for where, name in read if name not in logged[where])
    assert missing == []  # a renamed metric in a stage, or a typo here, shows up in this list

    text = "\n".join(b.text for b in report.blocks if isinstance(b, wr.MarkdownBlock))
    assert "| 0.0 | 0.0 |" in text and "| 0.1 | 0.0 |" in text  # the sweep's table
    assert "`finetune.lambda1`" in text  # the config differences between its rows
    assert any(isinstance(p, wr.RunComparer) for p in report_panels)


CHECK_IMAGES = ("<script>window.addEventListener('load', () => { for (const img of document.images) "
                "img.dataset.naturalWidth = img.naturalWidth; document.body.dataset.loaded = '1'; });</script>")


def _chromium(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([shutil.which("chromium"), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--virtual-time-budget=5000", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium on PATH; `make system-deps` installs it (CI does)")
def test_html_report_renders_in_headless_chromium(smoke_sweep, tmp_path):
    result = run_cli("report", "lambda_grid", f"paths.root={smoke_sweep}", *ONE_EPISODE, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    page = smoke_sweep / "reports" / "lambda_grid.html"
    assert str(page) in result.stdout
    shot = tmp_path / "report.png"
    assert _chromium("--window-size=1200,2400", f"--screenshot={shot}", page.as_uri()).returncode == 0
    assert shot.read_bytes()[:4] == b"\x89PNG" and shot.stat().st_size > 20_000

    probed = tmp_path / "probed.html"  # the page plus a script that records each image's decoded width
    probed.write_text(page.read_text().replace("</body>", CHECK_IMAGES + "</body>"))
    dom = _chromium("--dump-dom", probed.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert "<title>cowvla report: lambda_grid</title>" in dom.stdout and 'data-loaded="1"' in dom.stdout
    assert dom.stdout.count('<tr class="result">') == 2  # one row per run of the sweep
    widths = [int(w) for w in re.findall(r'data-natural-width="(\d+)"', dom.stdout)]
    assert len(widths) == dom.stdout.count("<img ") >= 5 and min(widths) > 0  # no broken image
    assert dom.stdout.count("<video ") >= 1 and dom.stdout.count('<details class="run">') > 8


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chromium") is None, reason="no chromium on PATH; `make system-deps` installs it (CI does)")
def test_html_report_of_a_train_names_each_rows_policy(tmp_path):
    trained = run_cli("train", "+ablation=motion_cot", *ONE_EPISODE, f"paths.root={tmp_path}", timeout=900)
    assert trained.returncode == 0, trained.stdout[-3000:] + trained.stderr[-3000:]
    assert run_cli("dashboard", "default", *ONE_EPISODE, f"paths.root={tmp_path}", timeout=300).returncode == 0
    assert run_cli("report", "default", *ONE_EPISODE, f"paths.root={tmp_path}", timeout=300).returncode == 0
    dom = _chromium("--dump-dom", (tmp_path / "reports" / "default.html").as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    rows = re.findall(r'<tr class="result"><td>(.*?)</td><td>(.*?)</td>', dom.stdout)
    assert sorted(policy for _, policy in rows) == sorted(["checkpoint", "scripted", "expert_chunks", "random",
                                                            "state_bc", "pixel_bc"])
    assert {ablation for ablation, _ in rows} == {"motion_cot"}
