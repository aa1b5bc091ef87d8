"""Constrained, batched, KV-cached decoding and ẑ prediction."""

import numpy as np
import pytest
import torch
from torch import nn

from cowvla.models.vla import (
    build_action_prompt,
    build_pretrain,
    collate,
    generate_action_chunks,
    generate_visual_tokens,
    predict_latent,
)
from cowvla.models.vla.generation import constrained_decode, left_pad


def _prompts(layout):
    return [
        build_action_prompt([1, 2, 3], [[0, 1, 2]], [], layout).input_ids.tolist(),
        build_action_prompt([4], [[3, 4, 5], [6, 7, 8]], [[1, 2, 3]], layout).input_ids.tolist(),
        build_action_prompt([5, 6], [[9, 9, 9]], [], layout, use_query=False).input_ids.tolist(),
    ]


def _bias_head(model, token_id, bias=100.0):
    """Replace the LM head by one that strongly prefers ``token_id``."""
    old = model.lm_head
    head = nn.Linear(old.in_features, old.out_features, bias=True)
    with torch.no_grad():
        head.weight.copy_(old.weight)
        head.bias.zero_()
        head.bias[token_id] = bias
    model.lm.set_output_embeddings(head)


def test_action_decoding_never_leaves_action_ids(model, layout):
    visual_id = layout.ranges["visual"].start + 3
    _bias_head(model, visual_id)
    prompts = _prompts(layout)
    with torch.no_grad():
        hidden, _ = model.hidden_states(torch.tensor([prompts[0]]), torch.ones(1, len(prompts[0])))
        assert model.lm_head(hidden[0, -1]).argmax().item() == visual_id  # unconstrained choice
    allowed = layout.allowed_mask(("action",), ("eoa",))
    for temperature in (0.0, 1.0):
        tokens, _, _ = constrained_decode(model, prompts, allowed, 12, layout.eoa_id, temperature,
                                       torch.Generator().manual_seed(0))
        assert tokens.shape[0] == 3 and allowed[tokens.numpy()].all()
    out = generate_action_chunks(model, prompts, max_new_tokens=12)
    assert all(0 <= t < layout.ranges["action"].size for chunk in out.local_ids for t in chunk)


def test_stops_at_eoa(model, layout):
    _bias_head(model, layout.eoa_id)
    out = generate_action_chunks(model, _prompts(layout), max_new_tokens=10)
    assert out.local_ids == [[], [], []] and out.finished == [True, True, True]


def test_cached_greedy_equals_uncached(model, layout):
    prompts = _prompts(layout)
    cached = generate_action_chunks(model, prompts, max_new_tokens=10, use_cache=True)
    uncached = generate_action_chunks(model, prompts, max_new_tokens=10, use_cache=False)
    assert cached.local_ids == uncached.local_ids and cached.finished == uncached.finished
    # the cache sums attention in another order: the same distribution up to float rounding
    for a, b in zip(cached.logprobs, uncached.logprobs):
        assert a == pytest.approx(b, abs=1e-5)
    assert any(len(c) > 1 for c in cached.local_ids)


def test_left_pad_masks_and_positions(layout):
    ids, mask, pos = left_pad([[5, 6, 7], [8]], layout.pad_id)
    assert ids.tolist() == [[5, 6, 7], [layout.pad_id, layout.pad_id, 8]]
    assert mask.tolist() == [[1, 1, 1], [0, 0, 1]]
    assert pos.tolist() == [[0, 1, 2], [0, 0, 0]]


def test_greedy_matches_argmax_of_a_plain_forward(model, layout):
    """Each decoded token is the constrained argmax of an unpadded, uncached forward pass, and
    its log-probability matches that pass (a position or cache slip would shift it)."""
    prompts = _prompts(layout)
    out = generate_action_chunks(model, prompts, max_new_tokens=6)
    allowed = torch.as_tensor(layout.allowed_mask(("action",), ("eoa",)))
    for prompt, chunk, finished, scores in zip(prompts, out.local_ids, out.finished, out.logprobs):
        new = layout.to_global("action", chunk).tolist() + ([layout.eoa_id] if finished else [])
        ids = torch.tensor([prompt + new])
        with torch.no_grad():
            hidden, _ = model.hidden_states(ids, torch.ones_like(ids))
            logits = model.lm_head(hidden[0]).masked_fill(~allowed, float("-inf"))
        n = len(prompt)
        steps = logits[n - 1 : n - 1 + len(chunk)]  # predictions of the returned tokens
        assert steps.argmax(-1).tolist() == new[: len(chunk)]
        expected = torch.log_softmax(steps, -1).gather(1, torch.tensor(new[: len(chunk)])[:, None])[:, 0]
        torch.testing.assert_close(torch.tensor(scores), expected, rtol=0, atol=1e-5)


def test_left_padded_batch_equals_one_by_one(model, layout):
    prompts = _prompts(layout)
    assert len({len(p) for p in prompts}) == 3  # really padded
    batched = generate_action_chunks(model, prompts, max_new_tokens=10)
    singles = [generate_action_chunks(model, [p], max_new_tokens=10) for p in prompts]
    assert batched.local_ids == [s.local_ids[0] for s in singles]
    assert batched.finished == [s.finished[0] for s in singles]


def test_sampling_is_reproducible_with_a_generator(model, layout):
    prompts = _prompts(layout)
    a = generate_action_chunks(model, prompts, 10, temperature=1.0, generator=torch.Generator().manual_seed(3))
    b = generate_action_chunks(model, prompts, 10, temperature=1.0, generator=torch.Generator().manual_seed(3))
    assert a == b


def test_visual_decoding_is_constrained_and_fixed_length(model, layout):
    _bias_head(model, layout.ranges["action"].start)
    seqs = [build_pretrain([1], [0, 1, 2], [3, 4, 5], layout),
            build_pretrain([1, 2, 3], [7, 8, 9], [3, 4, 5], layout)]
    prompts = [s.input_ids[: s.q_position + 2].tolist() for s in seqs]  # ... Q boi
    out = generate_visual_tokens(model, prompts, n_tokens=5)
    assert [len(f) for f in out.local_ids] == [5, 5]
    assert all(0 <= t < layout.ranges["visual"].size for f in out.local_ids for t in f)


def test_prompts_must_end_with_their_opening_token(model, layout):
    seq = build_pretrain([1], [0, 1], None, layout)
    with pytest.raises(ValueError, match="boa"):
        generate_action_chunks(model, [seq.input_ids.tolist()], 4)
    with pytest.raises(ValueError, match="motion_query"):
        predict_latent(model, [seq.input_ids.tolist()])


def test_predict_latent_matches_training_forward(model, layout):
    seqs = [build_pretrain([1, 2], [0, 1, 2], [3, 4, 5], layout), build_pretrain([3], [6, 7], None, layout)]
    D = model.config.latent_dim
    with torch.no_grad():
        z_train = model(collate(seqs, layout, [np.zeros(D, np.float32)] * 2)).z_hat
    z = predict_latent(model, [s.input_ids[: s.q_position + 1].tolist() for s in seqs])
    torch.testing.assert_close(z, z_train, rtol=1e-5, atol=1e-5)


def test_cached_visual_decoding_equals_uncached(model, layout):
    """The grid-cell embedding must follow the cache: a generated code gets the cell after the
    codes already decoded, not cell 0."""
    assert model.cell_embedding is not None
    seq = build_pretrain([1, 2], list(range(16)), list(range(16)), layout)
    prompt = [seq.input_ids[: seq.q_position + 2].tolist()]  # ... Q boi
    cached = generate_visual_tokens(model, prompt, n_tokens=16, use_cache=True)
    uncached = generate_visual_tokens(model, prompt, n_tokens=16, use_cache=False)
    assert cached.local_ids == uncached.local_ids
    np.testing.assert_allclose(cached.logprobs, uncached.logprobs, atol=1e-5)


def test_length_budget_makes_every_chunk_exactly_decodable(model, layout):
    """With per-token coefficient counts, each chunk spends exactly the budget and ends in eoa,
    although the untrained model left alone stops anywhere."""
    costs = np.random.default_rng(0).integers(1, 4, layout.ranges["action"].size)
    prompts = _prompts(layout)
    free = generate_action_chunks(model, prompts, max_new_tokens=13)
    assert any(costs[c].sum() != 12 for c in free.local_ids)
    _bias_head(model, layout.eoa_id)  # even a model that wants to stop at once must fill the chunk
    out = generate_action_chunks(model, prompts, max_new_tokens=13, token_lengths=costs, n_coefficients=12)
    assert out.finished == [True, True, True]
    assert all(costs[c].sum() == 12 for c in out.local_ids)


def test_length_budget_needs_room_for_the_whole_chunk(model, layout):
    costs = np.ones(layout.ranges["action"].size, dtype=int)
    with pytest.raises(ValueError, match="at least n_coefficients"):
        generate_action_chunks(model, _prompts(layout), max_new_tokens=12, token_lengths=costs, n_coefficients=12)
