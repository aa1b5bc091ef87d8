"""The disentanglement figure's claims on the cpu preset's benchmark (issues 5 and 21).

A freshly trained cpu-preset extractor must move the pixels of the arm's region more than an
arm-shaped region at a random place collects, demo by demo, when a still frame's structure gets
a demo's motion (cross-reconstruction), and let a linear probe read the end effector's
displacement over a clip from z_m much better than from z_s.

Slow tier: ``STEPS`` training steps instead of the preset's 1,000, so the thresholds are this
budget's own. It took 7.2 minutes of CPU time on one thread (22 minutes of wall time on a
loaded 2-core machine). One training at this budget measured z_m R² 0.54, z_s R² 0.05, an arm share
of 0.20 against 0.18 shifted, 14 of 16 demos above it (p = 0.002); the motion-swap share, 0.17
against 0.18, is not above chance yet and is not asserted. These are far from issue 21's targets
(arm share ≥ 0.5, z_m R² ≥ 0.8); docs/results.md, "The latent motion extractor", says what was
tried.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline
from tests.conftest import run_cli

pytestmark = pytest.mark.slow

STEPS = 400
PROBE_ZM = 0.4  # measured 0.54


def test_motion_latent_moves_the_arm_and_carries_its_displacement(tmp_path):
    overrides = ["+ablation=motion_cot", f"paths.root={tmp_path}", "tracker=none", "device=cpu", f"lme.optim.steps={STEPS}"]
    lme = run_pipeline(compose(overrides), target="lme", log=lambda line: None)["lme"].artifact
    metrics = lme.manifest["metrics"]
    assert metrics["holdout_motion_effect"] > 1.0  # the decoder uses z_m
    assert metrics["probe_zm_r2"] >= PROBE_ZM and metrics["probe_zs_r2"] <= 0.2, metrics

    result = run_cli("analyze", "cross-recon", *overrides, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "analysis" / "cross-recon"
    summary = json.loads((out / "cross_recon.json").read_text())["mean"]
    demos = pd.read_csv(out / "cross_recon_demos.csv")
    assert summary["n_demos"] == len(demos) == 16
    assert summary["sign_test_p"] < 0.05, demos[["mask_fraction", "shuffled_mean", "shuffled_p95"]]
    assert summary["mask_fraction"] > summary["shuffled_mean"], summary
