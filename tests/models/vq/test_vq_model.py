"""Visual tokenizer: shapes, id ranges and order, decoding, training, codebook maintenance."""

from __future__ import annotations

import pytest
import torch

from cowvla.models.vq import IMAGES, VisualTokenizer, codebook_usage
from tests.presets import vq_config


def tiny_images(n: int, size: int = 32, seed: int = 0) -> torch.Tensor:
    """Flat-coloured frames with one coloured square each, in [-1, 1]: (n, 3, size, size)."""
    g = torch.Generator().manual_seed(seed)
    images = (torch.rand(n, 3, 1, 1, generator=g) * 2 - 1).expand(n, 3, size, size).clone()
    side = size // 4
    for i in range(n):
        r, c = torch.randint(0, size - side, (2,), generator=g).tolist()
        images[i, :, r : r + side, c : c + side] = torch.rand(3, 1, 1, generator=g) * 2 - 1
    return images


def is_row_of(vectors: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """(n,) True where ``vectors[i]`` equals some row of ``rows`` exactly."""
    return (vectors[:, None] == rows[None]).all(-1).any(-1)


@pytest.fixture
def model() -> VisualTokenizer:
    torch.manual_seed(0)
    return VisualTokenizer(vq_config("smoke")).eval()


def test_encode_decode_shapes_and_ranges(model):
    images = tiny_images(3)
    ids = model.encode_ids(images)
    assert ids.dtype == torch.long and ids.shape == (3, model.tokens_per_image) == (3, 16)
    assert ids.min() >= 0 and ids.max() < model.codebook_size
    frames = model.decode_ids(ids)
    assert frames.shape == images.shape and frames.abs().max() <= 1.0
    assert torch.equal(model.encode_ids(images), ids)  # deterministic


def test_ids_are_nearest_codes_in_raster_order(model):
    images = tiny_images(2)
    latents = model.vq.encode(images).latents  # (B, C, g, g)
    flat = latents.permute(0, 2, 3, 1).reshape(2, -1, latents.shape[1])  # (B, g·g, C), row by row
    expected = torch.cdist(flat, model.vq.quantize.embedding.weight[None].expand(2, -1, -1)).argmin(-1)
    assert torch.equal(model.encode_ids(images), expected)


def test_decode_ids_matches_training_decoder(model):
    images = tiny_images(2)
    with torch.no_grad():
        out = model(images)
    torch.testing.assert_close(model.decode_ids(out.ids), out.reconstruction.clamp(-1, 1))


def test_bad_inputs_are_rejected(model):
    with pytest.raises(ValueError, match="expected images"):
        model.encode_ids(torch.zeros(1, 3, 64, 64))
    with pytest.raises(ValueError, match="visual ids must lie"):
        model.decode_ids(torch.full((1, 16), model.codebook_size))
    with pytest.raises(ValueError, match="expected ids"):
        model.decode_ids(torch.zeros(1, 15, dtype=torch.long))


def test_a_few_steps_reduce_the_loss():
    torch.manual_seed(0)
    model = VisualTokenizer(vq_config("smoke")).train()
    batch = {IMAGES: tiny_images(8)}
    opt = torch.optim.Adam(model.parameters(), lr=3e-4)
    losses = []
    for step in range(20):
        loss, metrics = model.training_losses(batch, step)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert set(metrics) == {"loss", "reconstruction", "codebook", "commitment", "psnr", "perplexity", "used_fraction"}
    assert all(torch.isfinite(torch.tensor(list(metrics.values()))))
    assert losses[-1] < 0.8 * losses[0]


def test_codebook_is_initialised_from_encoder_outputs():
    torch.manual_seed(0)
    model = VisualTokenizer(vq_config("smoke")).train()
    images = tiny_images(8)
    assert not model.codebook_initialised
    with torch.no_grad():
        latents = model.vq.encode(images).latents.permute(0, 2, 3, 1).reshape(-1, 8)
        out = model(images)
    assert model.codebook_initialised
    codes = model.vq.quantize.embedding.weight
    assert is_row_of(codes, latents).all()  # every code is a batch latent
    assert codebook_usage(out.ids, model.codebook_size)["used_fraction"] > 0.5
    with torch.no_grad():
        model(images)
    assert torch.equal(model.vq.quantize.embedding.weight, codes)  # only once


def test_dead_codes_are_restarted_from_the_batch():
    torch.manual_seed(0)
    model = VisualTokenizer(vq_config("smoke", codebook_init="uniform")).train()
    images = tiny_images(8)
    with torch.no_grad():
        model.vq.quantize.embedding.weight[1:] = 100.0  # unreachable codes
        model.code_usage[1:] = 0.0
        latents = model.vq.encode(images).latents.permute(0, 2, 3, 1).reshape(-1, 8)
        model(images)
    codes = model.vq.quantize.embedding.weight
    assert is_row_of(codes[1:], latents).all()
    assert torch.all(model.code_usage[1:] == 1.0)


def test_state_dict_round_trip_keeps_ids():
    torch.manual_seed(0)
    model = VisualTokenizer(vq_config("smoke")).train()
    images = tiny_images(4)
    with torch.no_grad():
        model(images)  # initialise the codebook
    torch.manual_seed(1)
    other = VisualTokenizer(vq_config("smoke"))
    other.load_state_dict(model.state_dict())
    assert other.codebook_initialised
    assert torch.equal(other.eval().encode_ids(images), model.eval().encode_ids(images))


def test_spatial_norm_decoder_trains():
    torch.manual_seed(0)
    cfg = vq_config("smoke", norm_type="spatial", block_out_channels=(32, 32, 32, 32), reconstruction_loss="mse")
    model = VisualTokenizer(cfg).train()
    loss, metrics = model.training_losses({IMAGES: tiny_images(2)}, 0)
    loss.backward()
    assert torch.isfinite(loss) and model.vq.quantize.embedding.weight.grad is not None
    assert model.eval().decode_ids(model.encode_ids(tiny_images(2))).shape == (2, 3, 32, 32)


def test_codebook_usage():
    assert codebook_usage(torch.arange(8), 8) == pytest.approx({"perplexity": 8.0, "used_fraction": 1.0})
    one_code = codebook_usage(torch.zeros(10, dtype=torch.long), 4)
    assert one_code == pytest.approx({"perplexity": 1.0, "used_fraction": 0.25})
