"""Run records: what reproduces a run is in its run.json, and a failing W&B loses nothing local."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from cowvla.cli import main
from cowvla.config.compose import compose
from cowvla.tracking import start_run


def test_run_json_records_code_seeds_inputs_libraries_and_config(tmp_path: Path, capsys):
    cfg = compose(["preset=smoke", f"paths.root={tmp_path}", "tracker=none", "seed=7"])
    with start_run(cfg, "vq", "0123456789abcdef", tmp_path / "runs", {"data": "feedbeef00000000"}) as run:
        run.summarize({"psnr": 30.0})
    info = json.loads((run.dir / "run.json").read_text())
    assert info["status"] == "finished" and info["inputs"] == {"data": "feedbeef00000000"}
    assert len(info["code"]["git_commit"]) == 40 and isinstance(info["code"]["git_dirty"], bool)
    assert info["code"]["package"] and info["libraries"]["torch"].split("+")[0] == torch.__version__.split("+")[0]
    assert {"hydra-core", "wandb", "transformers", "diffusers"} <= set(info["libraries"])
    assert info["seeds"]["seed"] == 7 and info["config"]["seed"] == 7
    assert info["config"]["benchmark"]["image_size"] == cfg.benchmark.image_size

    assert main(["runs", "show", run.dir.name[-12:], f"paths.root={tmp_path}"]) == 0
    shown = capsys.readouterr().out
    for expected in (f"run_id: {run.dir.name}", "inputs:\n  data: feedbeef00000000", "  seed: 7",
                     f"  git_commit: {info['code']['git_commit']}", f"  torch: {info['libraries']['torch']}",
                     "config:", "image_size: 32"):
        assert expected in shown


def test_runs_show_of_an_unknown_run_is_one_line(tmp_path: Path, capsys):
    assert main(["runs", "show", "nope", f"paths.root={tmp_path}"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "runs show nope: no run" in err


def test_wandb_failing_at_init_warns_once_and_keeps_the_local_run(tmp_path: Path, capsys, monkeypatch):
    monkeypatch.setenv("WANDB__SERVICE_WAIT", "0.001")  # wandb-core cannot come up in time: init raises
    cfg = compose(["preset=smoke", f"paths.root={tmp_path}", "tracker=wandb_offline"])
    with start_run(cfg, "vq", "0123456789abcdef", tmp_path / "runs") as run:
        run.log({"loss": 1.0}, step=1)
        run.summarize({"psnr": 30.0})
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(warnings) == 1 and warnings[0].startswith("warning: W&B failed at init")
    info = json.loads((run.dir / "run.json").read_text())
    assert info["status"] == "finished" and info["wandb_error"].startswith("at init:") and "wandb_id" not in info
    assert json.loads((run.dir / "summary.json").read_text()) == {"psnr": 30.0}
    assert json.loads((run.dir / "metrics.jsonl").read_text())["loss"] == 1.0


@pytest.mark.slow
def test_runs_rerun_reuses_then_rebuilds_an_identical_artifact_from_the_record(tmp_path: Path, capsys):
    root = f"paths.root={tmp_path}"
    assert main(["data", "generate", "preset=smoke", "tracker=none", root]) == 0
    run_id = next((tmp_path / "runs").glob("*-data-*")).name
    manifest = next((tmp_path / "artifacts" / "data").glob("*/manifest.json"))
    files = json.loads(manifest.read_text())["files"]
    capsys.readouterr()
    assert main(["runs", "rerun", run_id, root]) == 0
    assert "[reused] data" in capsys.readouterr().out
    assert main(["runs", "rerun", run_id, root, "stages.force=[data]"]) == 0
    assert "[ran   ] data" in capsys.readouterr().out
    assert json.loads(manifest.read_text())["files"] == files  # rebuilt from the record, bit for bit
