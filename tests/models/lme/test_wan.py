"""WanVAE: 1+4k frame check, latent shapes, loss interface, local from_diffusers."""

from __future__ import annotations

import math

import pytest
import torch

from cowvla.models.lme import VAELoss, WanVAE
from tests.presets import vae_loss_config, wan_config


@pytest.fixture
def wan() -> WanVAE:
    torch.manual_seed(0)
    return WanVAE(wan_config("smoke")).eval()


def test_sixteen_frames_raise_and_seventeen_work(make_clips):
    torch.manual_seed(0)
    model = WanVAE(wan_config("smoke", num_frames=17)).eval()
    message = r"need 1\+4k frames \(e.g. 17\); got 16, which diffusers would silently cut to 13"
    with pytest.raises(ValueError, match=message):
        model.encode(torch.zeros(1, 3, 16, 32, 32))
    with torch.no_grad():
        enc = model.encode(make_clips(1, 17))
    assert enc.latent.shape == (1, 2, 5, 8, 8)
    with pytest.raises(ValueError, match="need 1\\+4k frames"):
        wan_config("cpu", num_frames=16)


@torch.no_grad()
def test_latent_shapes_and_flattening(wan, make_clips):
    clips = make_clips(2, 5)
    enc = wan.encode(clips)
    assert enc.latent.shape == (2, *wan.config.latent_shape) == (2, 2, 2, 8, 8)
    z = wan.z(enc)
    assert z.shape == (2, wan.config.latent_dim) == (2, 256)
    assert torch.equal(wan.unflatten_z(z), enc.latent)
    recon = wan.decode(wan.unflatten_z(z))
    assert recon.shape == clips.shape and recon.abs().max() <= 1.0
    assert wan_config("paper").latent_dim == 16 * 5 * 28 * 28


def test_rejects_other_sizes(wan):
    with pytest.raises(ValueError, match=r"configured for \(B, 3, 5, 32, 32\) clips, got \(1, 3, 9, 32, 32\)"):
        wan.encode(torch.zeros(1, 3, 9, 32, 32))


def test_loss_interface_with_gan(wan, make_clips):
    wan.train()
    clips = make_clips(2, 5)
    criterion = VAELoss(vae_loss_config("smoke"))
    out = wan(clips)
    assert out.kl.shape == (2,) and torch.all(out.kl > 0)
    loss, metrics = criterion.generator_loss(clips, out, 0, wan.last_layer())
    assert math.isfinite(metrics["d_weight"]) and metrics["d_weight"] > 0
    loss.backward()
    assert wan.last_layer().grad is not None
    d_loss, _ = criterion.discriminator_loss(clips, out, 0)
    assert torch.isfinite(d_loss)


def test_from_diffusers_loads_a_local_folder(wan, make_clips, tmp_path):
    wan.vae.save_pretrained(tmp_path / "vae")
    loaded = WanVAE.from_diffusers(tmp_path / "vae", image_size=32, num_frames=5).eval()
    assert loaded.config == wan.config
    clips = make_clips(1, 5)
    with torch.no_grad():
        torch.testing.assert_close(loaded.encode(clips).latent, wan.encode(clips).latent)
