"""Contract tests shared by both latent-action models: shapes, ids, codebook side effects,
decode consistency, save/load, learning on moving squares, and the usage metrics."""

from __future__ import annotations

import math

import pytest
import torch

from cowvla.models.lam import FRAMES, LAPA, LAPAConfig, VillaX, VillaXConfig, codebook_usage

TINY = dict(image_size=32, patch_size=8, width=32, heads=2, encoder_depth=1, decoder_depth=1)


def lapa_inputs(frames: torch.Tensor) -> tuple[torch.Tensor, ...]:
    return frames[:, 0], frames[:, -1]


def villa_inputs(frames: torch.Tensor) -> tuple[torch.Tensor, ...]:
    return (frames.transpose(1, 2),)


CASES = {
    "lapa": (LAPA, LAPAConfig, lapa_inputs),
    "villa_x": (VillaX, VillaXConfig, villa_inputs),
}


@pytest.fixture(params=sorted(CASES))
def case(request):
    model_cls, config_cls, to_inputs = CASES[request.param]
    torch.manual_seed(0)
    return model_cls(config_cls(**TINY)), to_inputs


def codebook(model) -> torch.Tensor:
    return model.quantizer.vq.codebook.detach().clone()


def test_shapes_and_id_range(case, clips):
    model, to_inputs = case
    B, T = clips.shape[:2]
    c = model.config
    out = model(*to_inputs(clips))
    if isinstance(model, LAPA):
        ids_shape, frame_shape = (B, c.n_tokens), (B, 3, 32, 32)
        torch.testing.assert_close(out.target, clips[:, -1])
    else:
        ids_shape, frame_shape = (B, T - 1, c.n_tokens), (B, 3, T - 1, 32, 32)
        torch.testing.assert_close(out.target, clips[:, 1:].transpose(1, 2))
    assert out.recon.shape == out.target.shape == frame_shape
    assert out.ids.shape == ids_shape and out.ids.dtype == torch.int64
    assert out.latents.shape == ids_shape + (c.width,)
    assert out.commit_loss.ndim == 0
    ids = model.encode_ids(*to_inputs(clips))
    assert ids.shape == ids_shape and ids.dtype == torch.int64
    assert 0 <= ids.min() and ids.max() < c.codebook_size


def test_encode_never_updates_codebook_but_training_forward_does(case, clips):
    model, to_inputs = case
    model.train()
    before = codebook(model)
    model.encode_ids(*to_inputs(clips))
    torch.testing.assert_close(codebook(model), before, rtol=0, atol=0)
    model(*to_inputs(clips))
    assert not torch.equal(codebook(model), before)
    model.eval()
    after_train = codebook(model)
    model(*to_inputs(clips))
    torch.testing.assert_close(codebook(model), after_train, rtol=0, atol=0)


def test_decode_from_ids_matches_forward(case, clips):
    model, to_inputs = case
    model.eval()
    inputs = to_inputs(clips)
    with torch.no_grad():
        out = model(*inputs)
        current = inputs[0] if isinstance(model, LAPA) else inputs[0][:, :, :-1]
        recon = model.decode(current, out.ids)
    torch.testing.assert_close(recon, out.recon)


def test_state_dict_round_trip_reproduces_outputs(case, clips):
    model, to_inputs = case
    model.train()
    model(*to_inputs(clips))  # move the EMA codebook away from its initialisation
    model.eval()
    torch.manual_seed(1)
    fresh = type(model)(model.config).eval()
    fresh.load_state_dict(model.state_dict())
    with torch.no_grad():
        a, b = model(*to_inputs(clips)), fresh(*to_inputs(clips))
    assert torch.equal(a.ids, b.ids)
    torch.testing.assert_close(a.recon, b.recon)


def test_training_steps_lower_reconstruction_loss(case, clips):
    model, _ = case
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    history = []
    for step in range(20):
        loss, metrics = model.training_losses({FRAMES: clips}, step)
        opt.zero_grad()
        loss.backward()
        opt.step()
        history.append(metrics)
    assert set(history[0]) == {"loss", "recon_mse", "commit_loss", "perplexity", "used_fraction"}
    assert all(math.isfinite(v) for m in history for v in m.values())
    assert history[-1]["recon_mse"] < 0.5 * history[0]["recon_mse"]
    k = model.config.codebook_size
    assert 1.0 <= history[-1]["perplexity"] <= k and 0 < history[-1]["used_fraction"] <= 1


def test_codebook_usage_on_known_ids():
    uniform = codebook_usage(torch.arange(8).repeat(3), 8)
    assert uniform["perplexity"] == pytest.approx(8.0) and uniform["used_fraction"] == 1.0
    single = codebook_usage(torch.full((4, 5), 3), 8)
    assert single["perplexity"] == pytest.approx(1.0) and single["used_fraction"] == 1 / 8
    # p = (1/2, 1/4, 1/4) over 3 of 4 codes: H = 1.5 ln 2, perplexity 2 ** 1.5
    skewed = codebook_usage(torch.tensor([[0, 0], [1, 2]]), 4)
    assert skewed["perplexity"] == pytest.approx(2**1.5) and skewed["used_fraction"] == 0.75


@pytest.mark.parametrize(
    "overrides, message",
    [
        (dict(image_size=30, patch_size=8), "patch_size=8"),
        (dict(width=30, heads=4), "heads=4"),
        (dict(codebook_size=1), "codebook_size"),
        (dict(dead_code_threshold_ratio=1.0), "dead_code_threshold_ratio=1.0"),
    ],
)
@pytest.mark.parametrize("config_cls", [LAPAConfig, VillaXConfig])
def test_config_rejects_inconsistent_values(config_cls, overrides, message):
    with pytest.raises(ValueError, match=message):
        config_cls(**overrides)
