"""The disentanglement figure's claim on the built-in benchmark (issue 5).

Cross-reconstruction (a demo's first frame held still for the structure, the demo's moving clip
for the motion) must change pixels inside the arm's region more than an arm-shaped region at a
random place collects: demo by demo, more often than a coin flip would.

Slow tier: the cpu preset's extractor on the full 40-task benchmark (``benchmark=tabletop``,
on which the thresholds below were measured; the extractor takes about 10 minutes on 2 cores), then ``cowvla analyze cross-recon`` on 32 demos.
Two trainings of that extractor gave 27 and 29 of 32 demos above their baseline (p <= 1e-4);
on 16 demos the same two gave 14 and 13 (p = 0.002, 0.011), too close to the threshold for a
test that must not flake. With 600 steps instead of 1,000, 10 of 16 (p = 0.23).
"""

from __future__ import annotations

import json

import pandas as pd
import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline
from tests.conftest import run_cli

pytestmark = pytest.mark.slow


def test_cross_recon_changes_the_arm_region_more_than_shifted_masks(tmp_path):
    # The full 40-task benchmark these thresholds were measured on; the cpu preset's own
    # calibrated benchmark (tabletop_cpu) has fewer tasks and less clutter.
    overrides = ["+ablation=motion_cot", "benchmark=tabletop", f"paths.root={tmp_path}", "tracker=none", "device=cpu"]
    lme = run_pipeline(compose(overrides), target="lme", log=lambda line: None)["lme"].artifact
    assert lme.manifest["metrics"]["holdout_motion_effect"] > 1.0  # the decoder uses z_m

    result = run_cli("analyze", "cross-recon", *overrides, "analysis.n_demos=32", timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "analysis" / "cross-recon"
    summary = json.loads((out / "cross_recon.json").read_text())["mean"]
    demos = pd.read_csv(out / "cross_recon_demos.csv")
    assert summary["n_demos"] == len(demos) == 32
    assert summary["sign_test_p"] < 0.05, demos[["mask_fraction", "shuffled_mean", "shuffled_p95"]]
    assert summary["mask_fraction"] > summary["shuffled_mean"]
