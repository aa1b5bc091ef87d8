"""LatentMotionExtractor: shapes per preset, part-wise decoding, cross-reconstruction, training."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from cowvla.models.lme import LatentMotionExtractor, LMEConfig, VAELoss
from tests.presets import lme_config, vae_loss_config


def _meta_forward(config: LMEConfig):
    """Run a full forward on the meta device: exact shapes, no arithmetic (the paper preset costs ~7 s)."""
    with torch.device("meta"):
        model = LatentMotionExtractor(config)
        clip = torch.empty(1, 3, config.num_frames, config.image_size, config.image_size)
        return model, clip, model(clip)


def test_paper_preset_reproduces_the_paper_shapes():
    config = lme_config("paper")
    model, clip, out = _meta_forward(config)
    assert tuple(out.enc.z_s.shape) == (1, 4, 16, 7, 7)
    assert tuple(out.enc.z_m_h.shape) == (1, 8, 16, 7)
    assert tuple(out.enc.z_m_w.shape) == (1, 8, 16, 7)
    assert config.motion_dim == 1792
    assert tuple(model.z_m(out.enc).shape) == (1, 1792)
    assert tuple(out.recon.shape) == (1, 3, 16, 224, 224)
    assert tuple(model.decode_structure_only(out.enc.z_s).shape) == (1, 3, 16, 224, 224)
    assert tuple(model.decode_motion_only(out.enc.z_m_h, out.enc.z_m_w).shape) == (1, 3, 16, 224, 224)


@pytest.mark.parametrize("preset", ["paper", "cpu", "smoke"])
def test_config_shapes_match_the_model(preset):
    config = lme_config(preset)
    _, _, out = _meta_forward(config)
    assert tuple(out.enc.z_s.shape[1:]) == config.structure_shape
    assert tuple(out.enc.z_m_h.shape[1:]) == config.motion_shape
    assert tuple(out.enc.z_m_w.shape[1:]) == config.motion_shape
    d_m, f, s = config.motion_shape
    assert config.motion_dim == f * d_m * 2 * s


def test_smoke_forward_shapes_and_finite(smoke_model, smoke_clips):
    out = smoke_model(smoke_clips)
    assert out.recon.shape == smoke_clips.shape
    assert out.enc.z_s.shape == (4, 2, 2, 2, 2)
    assert out.enc.z_m_h.shape == out.enc.z_m_w.shape == (4, 2, 4, 2)
    assert out.enc.posterior_s.logvar.shape == out.enc.z_s.shape
    assert out.kl.shape == (4,) and torch.all(out.kl >= 0)
    assert torch.isfinite(out.recon).all()
    assert smoke_model.z_m(out.enc).shape == (4, 32)
    assert smoke_model.decode_structure_only(out.enc.z_s).shape == smoke_clips.shape
    assert smoke_model.decode_motion_only(out.enc.z_m_h, out.enc.z_m_w).shape == smoke_clips.shape


def test_split_z_m_inverts_flattening(smoke_model, smoke_clips):
    enc = smoke_model.encode(smoke_clips)
    z_m = smoke_model.z_m(enc)
    z_m_h, z_m_w = smoke_model.split_z_m(z_m)
    assert torch.equal(z_m_h, enc.z_m_h) and torch.equal(z_m_w, enc.z_m_w)
    with pytest.raises(ValueError, match=r"z_m must be \(B, 32\)"):
        smoke_model.split_z_m(z_m[:, :-1])


@torch.no_grad()
def test_cross_reconstruction_uses_structure_of_a_and_motion_of_b(smoke_model, smoke_clips):
    a, b = smoke_clips[:2], smoke_clips[2:]
    enc_a, enc_b = smoke_model.encode(a), smoke_model.encode(b)
    cross = smoke_model.cross_reconstruct(a, b)
    torch.testing.assert_close(cross, smoke_model.decode(enc_a.z_s, enc_b.z_m_h, enc_b.z_m_w))
    assert not torch.allclose(cross, smoke_model.cross_reconstruct(b, a))
    # Same clip on both sides is the ordinary (eval-mode, posterior-mean) reconstruction.
    torch.testing.assert_close(smoke_model.cross_reconstruct(a, a), smoke_model(a).recon)


@torch.no_grad()
def test_partwise_decoding_drops_the_other_contribution(smoke_model, smoke_clips):
    enc = smoke_model.encode(smoke_clips)
    s_only = smoke_model.decode_structure_only(enc.z_s)
    m_only = smoke_model.decode_motion_only(enc.z_m_h, enc.z_m_w)
    full = smoke_model.decode(enc.z_s, enc.z_m_h, enc.z_m_w)
    assert not torch.allclose(s_only, full) and not torch.allclose(m_only, full)
    # Leaving a part out is not the same as decoding zeroed latents (the MLP biases still add).
    zeros = torch.zeros_like(enc.z_m_h), torch.zeros_like(enc.z_m_w)
    assert not torch.allclose(s_only, smoke_model.decode(enc.z_s, *zeros))
    # Each part-only decode depends on its own part only.
    other = smoke_model.encode(smoke_clips.flip(0))
    assert not torch.allclose(s_only, smoke_model.decode_structure_only(other.z_s))
    assert not torch.allclose(m_only, smoke_model.decode_motion_only(other.z_m_h, other.z_m_w))


def test_encode_is_deterministic_unless_sampling(smoke_model, smoke_clips):
    e1, e2 = smoke_model.encode(smoke_clips), smoke_model.encode(smoke_clips)
    assert torch.equal(e1.z_m_h, e2.z_m_h) and torch.equal(e1.z_s, e2.z_s)
    assert torch.equal(e1.z_s, e1.posterior_s.mean)
    sampled = smoke_model.encode(smoke_clips, sample=True, generator=torch.Generator().manual_seed(3))
    post = sampled.posterior_s
    noise = torch.randn(post.mean.shape, generator=torch.Generator().manual_seed(3))
    torch.testing.assert_close(sampled.z_s, post.mean + torch.exp(0.5 * post.logvar) * noise)


def test_state_dict_round_trip(smoke_model, smoke_clips, tmp_path):
    torch.save(smoke_model.state_dict(), tmp_path / "lme.pt")
    torch.manual_seed(1)
    fresh = LatentMotionExtractor(lme_config("smoke")).eval()
    assert not torch.allclose(fresh(smoke_clips).recon, smoke_model(smoke_clips).recon)
    fresh.load_state_dict(torch.load(tmp_path / "lme.pt", weights_only=True))
    torch.testing.assert_close(fresh(smoke_clips).recon, smoke_model(smoke_clips).recon)


def test_rejects_clips_of_the_wrong_shape(smoke_model):
    with pytest.raises(ValueError, match=r"expects clips of shape \(B, 3, 4, 32, 32\), got \(1, 3, 5, 32, 32\)"):
        smoke_model.encode(torch.zeros(1, 3, 5, 32, 32))


def test_config_reports_offending_values():
    with pytest.raises(ValueError, match="image_size=60 must be divisible by .* = 8"):
        lme_config("cpu", image_size=60)
    with pytest.raises(ValueError, match=r"num_queries=17 must lie in \[1, num_frames=16\]"):
        lme_config("cpu", num_queries=17)
    assert lme_config("cpu", channels=[64, 128]).channels == (64, 128)  # YAML lists become tuples


def test_a_few_steps_reduce_reconstruction_loss(smoke_clips):
    torch.manual_seed(0)
    model = LatentMotionExtractor(lme_config("smoke")).train()
    criterion = VAELoss(vae_loss_config("smoke"))
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    opt_d = torch.optim.Adam(criterion.discriminator.parameters(), lr=2e-4)
    clips = smoke_clips[:2]
    losses = []
    for step in range(25):
        out = model(clips)
        loss, metrics = criterion.generator_loss(clips, out, step, model.last_layer())
        opt.zero_grad()
        loss.backward()
        opt.step()
        d_loss, _ = criterion.discriminator_loss(clips, out, step)
        opt_d.zero_grad()
        d_loss.backward()
        opt_d.step()
        losses.append(metrics["rec_loss"])
    assert all(torch.isfinite(torch.tensor(losses)))
    assert min(losses[-3:]) < 0.4 * losses[0], losses


def test_swap_effects_show_a_collapsed_motion_branch(smoke_clips):
    torch.manual_seed(0)
    model = LatentMotionExtractor(lme_config("smoke")).eval()
    live = model.swap_effects(smoke_clips)
    assert live["structure"] > 0 and live["motion"] > 0
    final = model.motion.up[-2]  # the last Linear before the ReLU: zeroed, motion adds a constant 0
    torch.nn.init.zeros_(final.weight)
    torch.nn.init.zeros_(final.bias)
    dead = model.swap_effects(smoke_clips)
    assert dead["motion"] == 0.0 and dead["structure"] > 0
    with pytest.raises(ValueError, match="at least 2 clips"):
        model.swap_effects(smoke_clips[:1])


def test_branch_layers_start_from_he_init_and_the_qformer_keeps_its_own():
    # With PyTorch's default init the decoder learned to ignore the motion branch on the built-in
    # benchmark (issue 5); the branches' weights are He-initialised instead.
    torch.manual_seed(0)
    model = LatentMotionExtractor(lme_config("cpu"))
    qformer = set(model.structure.qformer.modules())
    # Layers with at least 1,000 weights, enough for the sample std to be close (9 of the 12).
    layers = [m for branch in (model.motion, model.structure) for m in branch.modules()
              if isinstance(m, (nn.Conv2d, nn.Linear)) and m not in qformer and m.weight.numel() >= 1000]
    assert len(layers) >= 8
    for layer in layers:
        fan_in = layer.weight[0].numel()
        assert layer.weight.std().item() == pytest.approx((2 / fan_in) ** 0.5, rel=0.15), layer
    ffn = model.structure.qformer.layers[0].ffn[0]
    assert ffn.weight.std().item() < 0.8 * (2 / ffn.in_features) ** 0.5  # PyTorch's default, not He


def test_motion_fusion_options():
    clips = torch.rand(2, 3, 4, 32, 32, generator=torch.Generator().manual_seed(0)) * 2 - 1
    torch.manual_seed(0)
    summed = LatentMotionExtractor(lme_config("smoke", motion_fusion="sum")).eval()
    torch.manual_seed(0)  # the same weights
    product = LatentMotionExtractor(lme_config("smoke", motion_fusion="product")).eval()
    enc = product.encode(clips)
    v_h = product.motion._expand_axis(enc.z_m_h).unsqueeze(3)
    v_w = product.motion._expand_axis(enc.z_m_w).unsqueeze(4)
    torch.testing.assert_close(product.motion.expand(enc.z_m_h, enc.z_m_w), v_h * v_w)  # outer product per channel
    torch.testing.assert_close(summed.motion.expand(enc.z_m_h, enc.z_m_w), v_h + v_w)
    with pytest.raises(ValueError, match="motion_fusion='concat' must be 'sum' or 'product'"):
        lme_config("cpu", motion_fusion="concat")


def test_still_structure_takes_z_s_from_the_first_frame_only():
    torch.manual_seed(0)
    model = LatentMotionExtractor(lme_config("smoke")).eval()
    clips = torch.rand(2, 3, 4, 32, 32, generator=torch.Generator().manual_seed(0)) * 2 - 1
    mixed = model.encode(clips, still_structure=torch.tensor([True, False]))
    still = model.encode(clips[:, :, :1].expand_as(clips))
    moving = model.encode(clips)
    torch.testing.assert_close(mixed.z_s[0], still.z_s[0])
    torch.testing.assert_close(mixed.z_s[1], moving.z_s[1])
    torch.testing.assert_close(mixed.z_m_h, moving.z_m_h)  # the motion always reads the moving clip
    every = model.encode(clips, still_structure=True)
    torch.testing.assert_close(every.z_s, still.z_s)
    torch.testing.assert_close(every.z_m_w, moving.z_m_w)
