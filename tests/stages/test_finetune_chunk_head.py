"""Co-fine-tuning with the auxiliary chunk head (`finetune.chunk_regression_weight`) and shifted
observed images (`finetune.image_shift`)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.finetune import load_policy
from cowvla.stages.pipeline import run_pipeline
from cowvla.stages.vla_common import ObservedImages


@pytest.mark.parametrize("weight", [0.0, 2.0])
def test_the_chunk_head_is_built_and_weighted_only_when_asked_for(smoke_overrides, weight):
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
    ft = cfg.finetune
    parts = (metrics["final/loss/action_ce"] + weight * metrics["final/loss/chunk_l1"]
             + ft.lambda1 * metrics["final/loss/latent"]
             + ft.lambda2 * sum(metrics.get(f"final/loss/visual_{k}_ce", 0.0) for k in ("first", "future")))
    assert metrics["final/loss/total"] == pytest.approx(parts, rel=1e-4)
    assert 0 < metrics["final/loss/chunk_l1"] < 2.0  # a mean |error| of actions in [-1, 1]


def test_a_negative_chunk_weight_is_refused_by_name(smoke_overrides):
    with pytest.raises(UserError, match="finetune.chunk_regression_weight"):
        compose([*smoke_overrides, "finetune.chunk_regression_weight=-1"])


def test_image_shift_translates_each_windows_images_together_fresh_on_each_pass():
    frames = np.random.default_rng(0).integers(0, 256, (6, 16, 16, 3), dtype=np.uint8)
    rows = np.array([[0, 1], [2, 3], [4, 5]])
    first_pass = [0, 0, 0]
    plain = ObservedImages(frames, rows)([0, 1, 2], first_pass)
    shifted = ObservedImages(frames, rows, shift=2, seed=7)
    out = shifted([0, 1, 2], first_pass)
    assert out.shape == plain.shape
    torch.testing.assert_close(out, shifted([0, 1, 2], first_pass))  # a resumed run draws the same offsets
    torch.testing.assert_close(out[1:], shifted([1, 2], [0, 0]))  # and so does a rank holding part of the batch
    later = [shifted([0, 1, 2], [p, p, p]) for p in range(1, 6)]
    assert any(not torch.equal(out[b], again[b]) for again in later for b in range(3))  # a fresh offset per pass
    padded = torch.nn.functional.pad(plain.flatten(0, 1), (2, 2, 2, 2), mode="replicate").view(3, 2, 3, 20, 20)
    for b in range(3):  # both keyframes of a window moved by one offset within +-2 px
        matches = [(dy, dx) for dy in range(5) for dx in range(5)
                   if torch.equal(out[b], padded[b, :, :, dy:dy + 16, dx:dx + 16])]
        assert matches
    assert not torch.equal(out, plain)


def test_an_image_shift_of_half_the_frame_is_refused_by_name(smoke_overrides):
    with pytest.raises(UserError, match="finetune.image_shift"):
        compose([*smoke_overrides, "finetune.image_shift=16"])


def test_an_image_shift_without_a_visual_stem_is_refused_by_name(smoke_overrides):
    with pytest.raises(UserError, match="finetune.image_shift=2 .*visual_features=none"):
        compose([*smoke_overrides, "finetune.image_shift=2", "model.vla.visual_features=none"])
