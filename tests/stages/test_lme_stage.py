"""Stage ``lme`` with a generic-video phase: its training state stays out of the artifact."""

from __future__ import annotations

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline


def test_generic_phase_keeps_its_checkpoints_out_of_the_artifact(smoke_overrides):
    cfg = compose([*smoke_overrides, "lme.generic_steps=3"])
    artifact = run_pipeline(cfg, target="lme", log=lambda line: None)["lme"].artifact
    files = artifact.manifest["files"]
    assert "generic_model/model.safetensors" in files and "model/model.safetensors" in files
    assert not [name for name in files if "checkpoint" in name], files
    assert not list(artifact.path.rglob("*checkpoint*"))
