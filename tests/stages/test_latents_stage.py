"""Stage ``latents``: a node of the pipeline per consumer, forced like any other stage."""

from __future__ import annotations

import numpy as np

from cowvla.config.compose import compose
from cowvla.stages.pipeline import plan_keys, run_pipeline


def test_latents_feed_pretrain_and_finetune_and_can_be_forced(smoke_overrides):
    cfg = compose(smoke_overrides)
    keys = plan_keys(cfg, "finetune")
    assert {"latents/pretrain", "latents/finetune"} <= set(keys)
    first = run_pipeline(cfg, target="finetune", log=lambda line: None)
    for consumer in ("pretrain", "finetune"):
        manifest = first[consumer].artifact.manifest
        assert manifest["inputs"]["latents"] == keys[f"latents/{consumer}"] and "lme" not in manifest["inputs"]
    before = np.load(first["latents/finetune"].artifact.path / "latents.npz")["latents"]

    forced = run_pipeline(compose([*smoke_overrides, "stages.force=[latents]"]), target="finetune",
                          log=lambda line: None)
    assert [n for n, o in forced.items() if not o.reused] == ["latents/pretrain", "latents/finetune"]
    np.testing.assert_array_equal(np.load(forced["latents/finetune"].artifact.path / "latents.npz")["latents"], before)
