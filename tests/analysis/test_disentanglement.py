"""The disentanglement figure's claims on the cpu preset's benchmark (issues 5 and 21).

A freshly trained cpu-preset extractor must move the pixels of the arm's region more than an
arm-shaped region at a random place collects, demo by demo, when a still frame's structure gets
a demo's motion (cross-reconstruction), and let a linear probe read the end effector's
displacement over a clip from z_m much better than from z_s.

Slow tier: ``STEPS`` training steps instead of the preset's 1,000, so the thresholds are this
budget's own. One training at this budget (559 s on one loaded thread) measured z_m R² 0.87,
z_s R² 0.27 against 0.43 for z_s of the clip's first frame held still (0.51 and 0.04 on the
displacement that frame does not predict), an arm share of 0.34 against 0.18 shifted (16 of
16 demos above it), and a motion-swap share of 0.36 against 0.19.
Issue 21's targets (arm share ≥ 0.5, z_s ≤ 0.2) are not reached; docs/results.md, "The latent
motion extractor", says why z_s cannot go far below the still-frame reference here and where
the rest of the change falls.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline
from tests.conftest import run_cli

pytestmark = pytest.mark.slow

STEPS = 600
PROBE_ZM = 0.75  # measured 0.87
ARM_SHARE = 0.28  # measured 0.34; the shifted region collects 0.18


def test_motion_latent_moves_the_arm_and_carries_its_displacement(tmp_path):
    overrides = ["+ablation=motion_cot", f"paths.root={tmp_path}", "tracker=none", "device=cpu", f"lme.optim.steps={STEPS}"]
    lme = run_pipeline(compose(overrides), target="lme", log=lambda line: None)["lme"].artifact
    metrics = lme.manifest["metrics"]
    assert metrics["probe_zm_r2"] >= PROBE_ZM, metrics
    # z_s holds no more of the motion than the scene at the clip's start does.
    assert metrics["probe_zs_r2"] <= metrics["probe_zs_still_r2"] + 0.05, metrics
    # Of the motion the scene does not predict, z_m carries more than z_s.
    assert metrics["probe_zm_residual_r2"] > metrics["probe_zs_residual_r2"], metrics
    assert metrics["holdout_motion_effect"] > metrics["holdout_structure_effect"], metrics  # the swaps inverted

    result = run_cli("analyze", "cross-recon", *overrides, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "analysis" / "cross-recon"
    summary = json.loads((out / "cross_recon.json").read_text())["mean"]
    demos = pd.read_csv(out / "cross_recon_demos.csv")
    assert summary["n_demos"] == len(demos) == 16
    assert summary["sign_test_p"] < 0.05, demos[["mask_fraction", "shuffled_mean", "shuffled_p95"]]
    assert summary["mask_fraction"] >= ARM_SHARE and summary["mask_fraction"] > summary["shuffled_mean"], summary
    assert summary["swap_mask_fraction"] > summary["swap_shuffled_mean"], summary  # swapping z_m moves the arm
