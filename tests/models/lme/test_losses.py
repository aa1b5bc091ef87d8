"""VAELoss (reconstruction, KL, PatchGAN with adaptive weight, LPIPS from local files)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest
import torch

from cowvla.models.lme import LPIPS, DiagonalGaussian, LatentMotionExtractor, VAELoss
from cowvla.models.lme.losses import adaptive_weight, hinge_d_loss
from tests.presets import lme_config, vae_loss_config


def test_gaussian_kl_closed_form():
    standard = DiagonalGaussian(torch.zeros(2, 3, 4), torch.zeros(2, 3, 4))
    assert torch.equal(standard.kl(), torch.zeros(2))
    # KL(N(1, e) || N(0, 1)) per element = 0.5 (1 + e - 1 - 1) = (e - 1) / 2, over 12 elements.
    shifted = DiagonalGaussian(torch.ones(1, 3, 4), torch.ones(1, 3, 4))
    torch.testing.assert_close(shifted.kl(), torch.tensor([6 * (math.e - 1)]))


def test_reconstruction_is_a_mean_over_all_elements(smoke_model, smoke_clips):
    criterion = VAELoss(vae_loss_config("cpu", kl_weight=0.0, motion_weight=0.0))
    out = smoke_model(smoke_clips)
    loss, metrics = criterion.generator_loss(smoke_clips, out, 0, smoke_model.last_layer())
    expected = (out.recon - smoke_clips).abs().mean()
    torch.testing.assert_close(loss, expected)
    assert metrics["rec_loss"] == pytest.approx(expected.item())
    l2 = VAELoss(vae_loss_config("cpu", rec_loss="l2", kl_weight=0.0, motion_weight=0.0))
    torch.testing.assert_close(l2.generator_loss(smoke_clips, out, 0, smoke_model.last_layer())[0],
                               (out.recon - smoke_clips).pow(2).mean())


def test_motion_weight_counts_the_pixels_that_change_over_the_clip():
    # A still background with one pixel that flips between frames: with motion_weight the error
    # at that pixel counts 1 + α·m times as much as a still pixel's, m scaled to mean 1 per clip.
    clip = torch.zeros(1, 3, 4, 8, 8)
    clip[:, :, 1::2, 2, 3] = 1.0
    moving = torch.zeros_like(clip)
    moving[:, :, :, 2, 3] = 0.5
    still = torch.zeros_like(clip)
    still[:, :, :, 5, 5] = 0.5
    plain = VAELoss(vae_loss_config("cpu", kl_weight=0.0, motion_weight=0.0))
    weighted = VAELoss(vae_loss_config("cpu", kl_weight=0.0, motion_weight=3.0))

    def rec(criterion, error):
        out = SimpleNamespace(recon=clip + error, kl=torch.zeros(1))
        return criterion.generator_loss(clip, out, 0, None)[1]["rec_loss"]

    assert rec(plain, moving) == pytest.approx(rec(plain, still))
    # The moving pixel is 1 of 64 per frame and m is 0.5 there in every frame, so m = 64 at it;
    # the mean weight is 1 + 3 = 4, the moving pixel's 1 + 3·64 = 193, a still pixel's 1.
    assert rec(weighted, moving) == pytest.approx(rec(plain, moving) * 193 / 4)
    assert rec(weighted, still) == pytest.approx(rec(plain, still) / 4)
    with pytest.raises(ValueError, match="motion_weight=-1"):
        vae_loss_config("cpu", motion_weight=-1.0)


def test_kl_term_is_weighted_batch_mean(smoke_model, smoke_clips):
    criterion = VAELoss(vae_loss_config("cpu", kl_weight=0.5, motion_weight=0.0))
    out = smoke_model(smoke_clips)
    loss, metrics = criterion.generator_loss(smoke_clips, out, 0, smoke_model.last_layer())
    torch.testing.assert_close(loss, (out.recon - smoke_clips).abs().mean() + 0.5 * out.kl.mean())
    assert metrics["kl_loss"] == pytest.approx(out.kl.mean().item())


def test_gan_terms_start_at_disc_start_with_a_finite_adaptive_weight(smoke_clips):
    torch.manual_seed(0)
    model = LatentMotionExtractor(lme_config("smoke")).train()
    criterion = VAELoss(vae_loss_config("smoke", disc_start=5, gan_weight=0.05))
    out = model(smoke_clips)
    _, before = criterion.generator_loss(smoke_clips, out, 4, model.last_layer())
    assert before["d_weight"] == 0.0 and before["g_loss"] == 0.0
    d_before, d_metrics = criterion.discriminator_loss(smoke_clips, out, 4)
    assert d_before.item() == 0.0 and d_metrics["disc_factor"] == 0.0

    loss, after = criterion.generator_loss(smoke_clips, out, 5, model.last_layer())
    assert math.isfinite(after["d_weight"]) and after["d_weight"] > 0
    # The weight is λ_GAN · ‖∇L_rec‖ / (‖∇L_g‖ + eps) at the decoder's last layer.
    rec = (out.recon - smoke_clips).abs().mean()
    g = -criterion.discriminator(out.recon).mean()
    expected = 0.05 * adaptive_weight(rec, g, model.last_layer(), 1e4, 1e-4)
    assert after["d_weight"] == pytest.approx(expected.item(), rel=1e-4)
    loss.backward()
    assert model.last_layer().grad is not None and torch.isfinite(model.last_layer().grad).all()


def test_discriminator_loss_trains_only_the_discriminator(smoke_model, smoke_clips):
    criterion = VAELoss(vae_loss_config("smoke"))
    out = smoke_model(smoke_clips)
    d_loss, metrics = criterion.discriminator_loss(smoke_clips, out, 0)
    d_loss.backward()
    assert metrics["disc_factor"] == 1.0 and d_loss.item() > 0
    assert all(p.grad is not None for p in criterion.discriminator.parameters())
    assert all(p.grad is None for p in smoke_model.parameters())


def test_hinge_loss_values():
    assert hinge_d_loss(torch.full((4,), 2.0), torch.full((4,), -2.0)).item() == 0.0
    assert hinge_d_loss(torch.zeros(4), torch.zeros(4)).item() == 1.0


def test_no_discriminator_without_gan_weight(smoke_model, smoke_clips):
    criterion = VAELoss(vae_loss_config("cpu"))
    assert criterion.discriminator is None and not criterion.gan_active(10**9)
    with pytest.raises(RuntimeError, match="gan_weight > 0"):
        criterion.discriminator_loss(smoke_clips, smoke_model(smoke_clips), 0)


def test_perceptual_weight_without_local_weights_is_an_error():
    with pytest.raises(ValueError, match="perceptual_weight=0.05 needs local LPIPS weights"):
        vae_loss_config("paper")


def _write_lpips_files(tmp_path):
    """Random weights saved in torchvision's vgg16 and the lpips package's key layouts."""
    torch.manual_seed(0)
    ref = LPIPS()
    for p in ref.parameters():
        p.data.normal_(0, 0.05)
    vgg = {k: v.clone() for k, v in ref.state_dict().items() if k.startswith("features.")}
    vgg["classifier.0.weight"] = torch.zeros(2, 2)  # torchvision files carry the classifier too
    lin = {f"lin{i}.model.1.weight": ref.lins[i].weight.data.abs().clone() for i in range(5)}
    torch.save(vgg, tmp_path / "vgg16.pth")
    torch.save(lin, tmp_path / "vgg.pth")
    return tmp_path / "vgg16.pth", tmp_path / "vgg.pth", lin


def test_lpips_loads_local_weights_and_measures_distance(tmp_path):
    vgg_path, lin_path, lin = _write_lpips_files(tmp_path)
    lpips = LPIPS.from_pretrained(vgg_path, lin_path)
    assert torch.equal(lpips.lins[3].weight, lin["lin3.model.1.weight"])
    assert not any(p.requires_grad for p in lpips.parameters())
    g = torch.Generator().manual_seed(0)
    x = torch.rand(2, 3, 32, 32, generator=g) * 2 - 1
    y = torch.rand(2, 3, 32, 32, generator=g) * 2 - 1
    assert torch.allclose(lpips(x, x), torch.zeros(2))
    d_far, d_near = lpips(x, y), lpips(x, x + 0.05 * (y - x))
    assert torch.all(d_far > d_near) and torch.all(d_near > 0)


def test_lpips_rejects_files_of_another_layout(tmp_path):
    vgg_path, _, _ = _write_lpips_files(tmp_path)
    torch.save({"net.weight": torch.zeros(1)}, tmp_path / "other.pth")
    with pytest.raises(ValueError, match="do not fit: missing"):
        LPIPS.from_pretrained(vgg_path, tmp_path / "other.pth")


def test_paper_loss_with_local_lpips_adds_the_perceptual_term(tmp_path, smoke_model, smoke_clips):
    vgg_path, lin_path, _ = _write_lpips_files(tmp_path)
    criterion = VAELoss(vae_loss_config("paper", lpips_vgg_path=str(vgg_path), lpips_lin_path=str(lin_path)))
    out = smoke_model(smoke_clips)
    loss, metrics = criterion.generator_loss(smoke_clips, out, 0, smoke_model.last_layer())
    assert metrics["p_loss"] > 0
    expected = metrics["rec_loss"] + 0.05 * metrics["p_loss"] + 1e-6 * metrics["kl_loss"]  # GAN starts at 20001
    assert loss.item() == pytest.approx(expected, rel=1e-5)
