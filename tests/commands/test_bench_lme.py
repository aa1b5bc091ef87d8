"""`cowvla bench lme` on the smoke preset: each setting timed on the same clips, the perceptual term
timed through the real LPIPS loader when no weights are on disk."""

import json

import pytest
import torch

from cowvla.cli import main
from cowvla.commands.bench_lme import untrained_lpips_files
from cowvla.models.lme.lpips import LPIPS


def test_bench_lme_times_the_configured_loss_beside_each_compared_setting(smoke_overrides, tmp_path, capsys):
    code = main(["bench", "lme", "--steps", "1", "--warmup", "0", "threads=1", *smoke_overrides,
                 "--compare", "model.vae_loss.perceptual_weight=0.05", "--compare", "model.vae_loss.gan_weight=0"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    rows = result["rows"]
    assert [r["setting"] for r in rows] == ["configured", "model.vae_loss.perceptual_weight=0.05", "model.vae_loss.gan_weight=0"]
    assert result["clip_shape"] == [2, 3, 16, 32, 32]  # the smoke preset's lme batch, f = 16, 32x32 frames
    for r in rows:
        assert r["step_s"] > 0 and r["clips_per_s"] == pytest.approx(2 / r["step_s"])
        assert r["stage_minutes"] == pytest.approx(r["stage_steps"] * r["step_s"] / 60)
        assert r["step_cost"] == pytest.approx(r["step_s"] / rows[0]["step_s"])
    # the smoke preset trains a discriminator; the perceptual row adds LPIPS with untrained weights
    assert [(r["lpips_weights"], r["discriminator"]) for r in rows] == [
        ("none", True), ("untrained (timing only)", True), ("none", False)]
    assert not (tmp_path / "artifacts").exists()  # a bench trains nothing it keeps


def test_untrained_lpips_files_load_through_the_real_loader(tmp_path):
    lpips = LPIPS.from_pretrained(*untrained_lpips_files(tmp_path))
    x = torch.rand(2, 3, 32, 32) * 2 - 1
    assert torch.allclose(lpips(x, x), torch.zeros(2))
    assert (lpips(x, -x) > 0).all()
