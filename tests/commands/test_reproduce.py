"""``cowvla reproduce``: each seed's chain from an empty root, its row, and a rerun that resumes it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import SMOKE, run_cli

pytestmark = pytest.mark.slow
QUICK_EVAL = [*SMOKE, "eval.episodes_per_task=1", "eval.n_videos=0"]


def test_two_seeds_from_empty_roots_then_a_rerun_resumes_them(tmp_path: Path):
    first = run_cli("reproduce", "--seeds", "0,1", *QUICK_EVAL, f"paths.root={tmp_path}", timeout=900)
    assert first.returncode == 0, first.stderr[-3000:]
    record = json.loads((tmp_path / "reproduce" / "reproduce.json").read_text())
    runs = record["runs"]
    assert [r["seed"] for r in runs] == [0, 1] and record["ablation"] == "motion_cot"
    assert all(r["reused"] == [] for r in runs)  # nothing came from another run
    assert {r["root"] for r in runs} == {str(tmp_path / "reproduce" / "seed0"), str(tmp_path / "reproduce" / "seed1")}
    # The two seeds trained their own upstream stages.
    assert runs[0]["stage_seconds"].keys() == runs[1]["stage_seconds"].keys() >= {"vq", "lme", "pretrain", "finetune"}
    vq_keys = {p.name for seed in (0, 1) for p in (tmp_path / "reproduce" / f"seed{seed}" / "artifacts" / "vq").iterdir()
               if not p.name.startswith(".")}
    assert len(vq_keys) == 2
    fixed = [r["fixed"]["average"]["success"] for r in runs]
    printed = first.stdout.splitlines()
    assert printed[-2].startswith("mean ± std over 2 seed(s): fixed ") and record["row"][-1] == printed[-2]
    assert f"{sum(fixed) / 2:.3f}" in printed[-2]

    again = run_cli("reproduce", "--seeds", "0,1", *QUICK_EVAL, f"paths.root={tmp_path}", timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    rerun = json.loads((tmp_path / "reproduce" / "reproduce.json").read_text())["runs"]
    assert all(set(r["reused"]) == set(r["stage_seconds"]) for r in rerun)  # resumed: every stage reused
    assert [r["fixed"] for r in rerun] == [r["fixed"] for r in runs]
    assert again.stdout.splitlines()[-2] == printed[-2]
