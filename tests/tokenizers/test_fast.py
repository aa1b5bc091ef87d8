"""FAST action tokenizer: error bound, compression, malformed sequences, persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.fft
from hypothesis import given, settings
from hypothesis import strategies as st

from cowvla.tokenizers.fast import FastTokenizer


def smooth_chunks(rng: np.random.Generator, n: int, length: int, dims: int, noise: float = 0.01) -> np.ndarray:
    """Random sinusoids (under 1.5 periods per chunk) with a little noise: (n, length, dims)."""
    t = np.linspace(0.0, 1.0, length)[None, :, None]
    freq = rng.uniform(0.1, 1.5, (n, 1, dims))
    phase = rng.uniform(0.0, 2 * np.pi, (n, 1, dims))
    amp = rng.uniform(0.2, 2.0, (n, 1, dims))
    offset = rng.uniform(-1.0, 1.0, (1, 1, dims))
    return offset + amp * np.sin(2 * np.pi * freq * t + phase) + rng.normal(0.0, noise, (n, length, dims))


def rounding_bound(length: int, scale: float) -> float:
    """Worst case of ``|IDCT(e)|_inf`` in normalised units over rounding errors ``|e_k| <= 0.5/scale``.

    ``x̂ − x = Dᵀe`` with D the orthonormal DCT-II matrix, so each time step's error is at most
    ``0.5/scale · Σ_k |D[k, t]|``; the maximum over t of that column L1 norm is attained by some
    sign pattern of e, so the bound is tight. By Cauchy–Schwarz it is ≤ ``0.5/scale · sqrt(l_a)``.
    """
    dct_matrix = scipy.fft.dct(np.eye(length), axis=0, norm="ortho")  # (k, t)
    return 0.5 / scale * np.abs(dct_matrix).sum(axis=0).max()


@pytest.fixture(scope="module")
def fitted() -> tuple[FastTokenizer, np.ndarray]:
    rng = np.random.default_rng(0)
    chunks = smooth_chunks(rng, 600, 10, 7)
    return FastTokenizer.fit(chunks, vocab_size=512), smooth_chunks(np.random.default_rng(1), 50, 10, 7)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    length=st.integers(2, 16),
    dims=st.integers(1, 4),
    scale=st.floats(2.0, 50.0),
)
def test_round_trip_error_within_rounding_bound(seed, length, dims, scale):
    rng = np.random.default_rng(seed)
    chunks = smooth_chunks(rng, 40, length, dims)
    tok = FastTokenizer.fit(chunks, vocab_size=1024, scale=scale)
    recon = tok.decode(tok.encode(chunks))
    clipped = np.clip(chunks, tok.q01, tok.q99)  # quantile clipping is the only other loss
    bound = rounding_bound(length, scale) * (tok.q99 - tok.q01) / 2  # per dimension, action units
    assert rounding_bound(length, scale) <= 0.5 / scale * np.sqrt(length) + 1e-12
    assert np.all(np.abs(recon - clipped) <= bound + 1e-9)


def test_compression_on_smooth_chunks(fitted):
    tok, held_out = fitted
    report = tok.compression_report(held_out)
    assert report.raw_values == 70
    assert report.mean_tokens < report.raw_values / 1.5
    assert report.compression_ratio == pytest.approx(70 / report.mean_tokens)
    assert report.max_abs_rounding_error <= report.max_abs_error
    assert report.max_abs_rounding_error <= rounding_bound(10, tok.scale) * (tok.q99 - tok.q01).max() / 2
    assert 1 < tok.vocab_size <= 512


def test_ids_are_local_and_within_vocab(fitted):
    tok, held_out = fitted
    ids = tok.encode(held_out)
    assert len(ids) == len(held_out)
    flat = np.concatenate(ids)
    assert flat.min() >= 0 and flat.max() < tok.vocab_size
    assert sorted(tok.bpe.get_vocab().values()) == list(range(tok.vocab_size))


def test_coefficients_are_flattened_frequency_major():
    rng = np.random.default_rng(2)
    chunks = smooth_chunks(rng, 200, 8, 3)
    tok = FastTokenizer.fit(chunks, vocab_size=256)
    level = np.array([0.3, -0.5, 0.9])  # normalised value of each dimension
    constant = np.broadcast_to(level * (tok.q99 - tok.q01) / 2 + (tok.q99 + tok.q01) / 2, (1, 8, 3))
    ints = [ord(c) + tok.min_token for c in tok.bpe.decode(tok.encode(constant)[0])]
    # A chunk constant in time has only DC coefficients: the first A integers, then zeros.
    np.testing.assert_array_equal(ints[:3], np.rint(level * np.sqrt(8) * tok.scale))
    assert ints[3:] == [0] * (8 * 3 - 3)


def test_strict_decode_raises_on_truncated_sequence(fitted):
    tok, held_out = fitted
    ids = tok.encode(held_out[:1])[0]
    with pytest.raises(ValueError, match="expected 70"):
        tok.decode([ids[:-1]])
    with pytest.raises(ValueError, match="expected 70"):
        tok.decode([ids + ids])
    with pytest.raises(ValueError, match="outside the vocabulary"):
        tok.decode([ids + [tok.vocab_size]])


def test_relaxed_decode_repairs_and_counts(fitted):
    tok, held_out = fitted
    ids = tok.encode(held_out[:3])
    exact = tok.decode(ids)
    assert tok.reset_decode_stats().repaired == 0
    repaired = tok.decode([ids[0][:-1], ids[1] + ids[1], ids[2] + [tok.vocab_size + 5]], strict=False)
    stats = tok.reset_decode_stats()
    assert repaired.shape == (3, 10, 7) and np.all(np.isfinite(repaired))
    assert (stats.sequences, stats.repaired, stats.padded, stats.truncated, stats.unknown_ids) == (3, 3, 1, 1, 1)
    assert stats.repair_rate == 1.0
    # The dropped tail holds high-frequency coefficients: the padded chunk stays near the original,
    # the truncated one keeps exactly the first copy, the unknown id is simply dropped.
    span = tok.q99 - tok.q01
    assert np.all(np.abs(repaired[0] - exact[0]) <= 0.25 * span)
    np.testing.assert_allclose(repaired[1:], exact[1:])
    tok.decode(ids, strict=False)
    assert tok.decode_stats.sequences == 3 and tok.decode_stats.repaired == 0


def test_broken_multibyte_symbol_is_detected():
    # scale 40 over l_a=10 spans ~250 integers, so characters above 127 take two UTF-8 bytes.
    rng = np.random.default_rng(3)
    chunks = smooth_chunks(rng, 300, 10, 2)
    tok = FastTokenizer.fit(chunks, vocab_size=600, scale=40.0)
    assert tok.max_token - tok.min_token >= 128
    lone_byte = next(i for i in range(tok.vocab_size) if "\ufffd" in tok.bpe.decode([i]))
    with pytest.raises(ValueError, match="alphabet"):
        tok.decode([[lone_byte]])
    tok.decode([[lone_byte]], strict=False)
    assert tok.decode_stats.bad_chars >= 1 and tok.decode_stats.padded == 1


def test_any_clipped_chunk_encodes_even_beyond_fitting_data():
    rng = np.random.default_rng(4)
    tok = FastTokenizer.fit(smooth_chunks(rng, 50, 5, 2), vocab_size=256)
    extremes = np.stack([np.full((5, 2), 1e3), np.full((5, 2), -1e3), np.tile([[1e3], [-1e3]], (1, 5)).T])
    recon = tok.decode(tok.encode(extremes))
    bound = rounding_bound(5, tok.scale) * (tok.q99 - tok.q01) / 2
    assert np.all(np.abs(recon - np.clip(extremes, tok.q01, tok.q99)) <= bound + 1e-9)
    dc_rounding = 0.5 / tok.scale / np.sqrt(5) * (tok.q99 - tok.q01) / 2  # only the DC term is non-zero
    np.testing.assert_allclose(recon[0], np.broadcast_to(tok.q99, (5, 2)), atol=1e-9 + dc_rounding.max())


def test_encode_rejects_coefficients_outside_the_tokenizer_range(fitted):
    tok, held_out = fitted
    narrow = FastTokenizer(tok.bpe, tok.scale, -3, 3, tok.chunk_length, tok.action_dim, tok.q01, tok.q99)
    with pytest.raises(ValueError, match="outside the tokenizer's range"):
        narrow.encode(held_out)
    with pytest.raises(ValueError, match="expected chunks"):
        tok.encode(np.zeros((1, 6, 7)))


def test_constant_dimension_round_trips():
    rng = np.random.default_rng(5)
    chunks = smooth_chunks(rng, 100, 6, 2)
    chunks[..., 1] = 0.7  # e.g. a gripper that never moves
    tok = FastTokenizer.fit(chunks, vocab_size=256)
    recon = tok.decode(tok.encode(chunks))
    np.testing.assert_allclose(recon[..., 1], 0.7)


def test_fit_rejects_vocab_smaller_than_alphabet():
    chunks = smooth_chunks(np.random.default_rng(6), 100, 10, 2)
    with pytest.raises(ValueError, match="alphabet"):
        FastTokenizer.fit(chunks, vocab_size=8)


def test_save_load_round_trip(fitted, tmp_path):
    tok, held_out = fitted
    tok.save(tmp_path)
    meta = json.loads((tmp_path / "fast.json").read_text())
    assert {"scale", "min_token", "chunk_length", "action_dim", "q01", "q99"} <= set(meta)
    loaded = FastTokenizer.load(tmp_path)
    ids = tok.encode(held_out)
    assert loaded.encode(held_out) == ids
    assert loaded.vocab_size == tok.vocab_size
    np.testing.assert_array_equal(loaded.decode(ids), tok.decode(ids))


def test_token_lengths_count_the_coefficients_each_id_decodes_to():
    chunks = np.random.default_rng(3).uniform(-1, 1, (200, 10, 3))
    fast = FastTokenizer.fit(chunks, vocab_size=300)
    lengths = fast.token_lengths()
    assert lengths.shape == (fast.vocab_size,) and lengths.min() >= 1 and lengths.max() > 1
    for ids in fast.encode(chunks[:50]):
        assert lengths[ids].sum() == fast.num_coefficients
