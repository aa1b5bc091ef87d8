"""Co-fine-tuning with the auxiliary chunk head (`finetune.chunk_regression_weight`)."""

from __future__ import annotations

import json

import pytest

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.finetune import load_policy
from cowvla.stages.pipeline import run_pipeline


@pytest.mark.parametrize("weight", [0.0, 2.0])
def test_the_chunk_head_trains_beside_fast_and_the_policy_still_decodes_tokens(smoke_overrides, weight):
    cfg = compose([*smoke_overrides, "+ablation=motion_cot", f"finetune.chunk_regression_weight={weight}",
                   "finetune.curve_every=0"])
    finetune = run_pipeline(cfg, target="finetune", log=lambda line: None)["finetune"].artifact
    metrics = json.loads((finetune.path / "manifest.json").read_text())["metrics"]
    policy = load_policy(finetune)
    if weight == 0:  # the paper's objective: no head, no term
        assert policy.decoder.chunk_head is None and "final/loss/chunk_l1" not in metrics
        return
    # The pretrained decoder has no chunk head; fine-tuning adds one of l_a x A outputs.
    assert policy.decoder.chunk_head is not None
    assert policy.decoder.config.chunk_dim == cfg.finetune.chunk_len * policy.fast.action_dim
    total = metrics["final/loss/total"]
    parts = metrics["final/loss/action_ce"] + weight * metrics["final/loss/chunk_l1"]
    assert total >= parts - 1e-4  # the λ-weighted latent and visual terms come on top
    assert 0 < metrics["final/loss/chunk_l1"] < 2.0  # a mean |error| of actions in [-1, 1]


def test_a_negative_chunk_weight_is_refused_by_name(smoke_overrides):
    with pytest.raises(UserError, match="finetune.chunk_regression_weight"):
        compose([*smoke_overrides, "finetune.chunk_regression_weight=-1"])
