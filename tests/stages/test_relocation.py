"""A trained root moved elsewhere still evaluates: artifacts name their inputs by key, not path."""

from __future__ import annotations

import json

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline
from tests.conftest import SMOKE


def test_a_moved_root_evaluates_its_finetune_checkpoint(tmp_path):
    before, after = tmp_path / "before", tmp_path / "after"
    finetune = run_pipeline(compose([*SMOKE, f"paths.root={before}"]), target="finetune",
                            log=lambda line: None)["finetune"].artifact
    assert str(before) not in (finetune.path / "vla.json").read_text()
    before.rename(after)
    moved = after / "artifacts" / "finetune" / finetune.key
    cfg = compose([*SMOKE, f"paths.root={after}", f"eval.checkpoint={moved}", "eval.episodes_per_task=1",
                   "eval.n_videos=0"])
    outcomes = run_pipeline(cfg, target="eval", log=lambda line: None)
    assert list(outcomes) == ["eval"]  # the moved checkpoint's chain is not rebuilt
    summary = json.loads((outcomes["eval"].artifact.path / "summary.json").read_text())
    assert summary["average"]["n"] > 0
    assert not before.exists()
