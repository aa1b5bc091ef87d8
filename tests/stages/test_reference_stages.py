"""The ladder's reference stages: trained from the data alone, shared by every variant, and
evaluated through ``eval.policy`` on the validation seeds as well as the evaluation seeds."""

from __future__ import annotations

import json

import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import plan_keys, run_pipeline
from tests.conftest import SMOKE

NO_VIDEOS = [*SMOKE, "eval.n_videos=0"]


@pytest.mark.parametrize("policy", ["state_bc", "pixel_bc"])
def test_eval_of_a_reference_policy_trains_it_first_and_records_its_budget(tmp_path, policy):
    cfg = compose([*NO_VIDEOS, f"paths.root={tmp_path}", f"eval.policy={policy}", "eval.initial_states=validation"])
    outcomes = run_pipeline(cfg, target="eval", log=lambda line: None)
    assert list(outcomes) == ["data", policy, "eval"]
    metrics = outcomes[policy].artifact.metrics
    assert metrics["steps"] == cfg.reference[policy].optim.steps and metrics["train_seconds"] > 0
    assert metrics["samples_seen"] == metrics["steps"] * cfg.reference[policy].optim.batch_size
    assert (outcomes[policy].artifact.path / "model" / "model.safetensors").is_file()
    summary = json.loads((outcomes["eval"].artifact.path / "summary.json").read_text())
    suites = summary["suites"].values()
    assert summary["average"]["n"] == 40 and summary["average"]["successes"] == sum(s["successes"] for s in suites)
    # ten episodes a suite: the average progress is the mean of the suites'
    assert summary["average"]["progress"]["mean"] == pytest.approx(sum(s["progress"]["mean"] for s in suites) / 4)


def test_reference_artifacts_do_not_depend_on_the_variant():
    keys = [plan_keys(compose([*NO_VIDEOS, f"+ablation={a}", "eval.policy=pixel_bc"])) for a in ("wo_la", "motion_cot")]
    assert keys[0]["pixel_bc"] == keys[1]["pixel_bc"]
