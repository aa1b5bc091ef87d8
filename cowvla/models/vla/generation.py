"""Constrained, batched, KV-cached decoding with the VLA decoder (paper §3.4 inference).

Closed-loop control decodes one FAST action chunk per environment after a prompt ending in
``boa`` (see `sequences.build_action_prompt`); many environments share one forward pass.
Prompts of different lengths are left-padded, with an attention mask hiding the pads and
position ids counting only real tokens, so a row decodes exactly as it would alone. At every
step the logits outside the allowed ids are set to −inf, so, e.g., an action chunk can only
hold FAST tokens and its closing ``eoa`` whatever the model prefers. Given each FAST token's
coefficient count, a chunk is also held to exactly l_a × A coefficients: a token that would
overshoot is masked and ``eoa`` is allowed only once the count is met, so every chunk decodes
without repair (BPE tokens cover 1 to many coefficients; a small decoder miscounts otherwise).

`generate_visual_tokens` decodes a fixed number of VQ codes after a prompt ending in ``boi``
(the future-frame analysis), `predict_latent` returns ẑ for prompts ending in Q. All three
run under ``torch.no_grad``; call ``model.eval()`` first when the backbone has dropout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cowvla.models.vla.decoder import VLADecoder


@dataclass
class GeneratedTokens:
    """Per-row decoded tokens.

    Attributes:
        local_ids: one list per prompt of the generated modality's local ids (FAST ids for
            actions, VQ codes for images), the stop token excluded.
        finished: per prompt, whether the stop token (``eoa``) was emitted before the limit;
            always True for fixed-length visual decoding.
        logprobs: per prompt, the log-probability of each token of ``local_ids`` under the
            constrained distribution (temperature 1), e.g. for the confidence of a chunk.
    """

    local_ids: list[list[int]]
    finished: list[bool]
    logprobs: list[list[float]]


def left_pad(prompts: list[list[int]], pad_id: int, device: torch.device | str = "cpu"):
    """``input_ids``, ``attention_mask`` and ``position_ids``, each ``(B, L_max)``, left-padded."""
    if not prompts or any(len(p) == 0 for p in prompts):
        raise ValueError("need at least one prompt, and no empty prompt")
    B, L = len(prompts), max(len(p) for p in prompts)
    input_ids = torch.full((B, L), pad_id, dtype=torch.long)
    attention_mask = torch.zeros((B, L), dtype=torch.long)
    for i, p in enumerate(prompts):
        input_ids[i, L - len(p) :] = torch.as_tensor(p, dtype=torch.long)
        attention_mask[i, L - len(p) :] = 1
    position_ids = (attention_mask.cumsum(-1) - 1).clamp(min=0)
    return input_ids.to(device), attention_mask.to(device), position_ids.to(device)


@torch.no_grad()
def constrained_decode(
    model: VLADecoder,
    prompts: list[list[int]],
    allowed: np.ndarray,
    max_new_tokens: int,
    stop_id: int | None = None,
    temperature: float = 0.0,
    generator: torch.Generator | None = None,
    use_cache: bool = True,
    costs: np.ndarray | None = None,
    budget: int = 0,
    images: torch.Tensor | None = None,
    image_mask: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Decode up to ``max_new_tokens`` global ids per prompt, only ids where ``allowed`` is True.

    With ``costs (V,)`` (what each id spends) a row may only take ids it can still afford out of
    ``budget`` and may emit ``stop_id`` only once it has spent exactly ``budget``.

    Greedy when ``temperature == 0``, else sampling from ``softmax(logits / temperature)``.
    Stops early once every row has emitted ``stop_id``; a finished row keeps emitting
    ``stop_id``. ``use_cache=False`` re-runs the whole sequence each step (a reference for the
    cached path). ``images``/``image_mask`` are the prompts' observed images (see
    `VLADecoder.embed`); they enter with the prompt, before any generated token. Returns ``tokens (B, T)``, their ``logprobs (B, T)`` under the constrained
    distribution at temperature 1, and ``finished (B,)`` bool.
    """
    device = model.motion_query.device
    input_ids, attention_mask, position_ids = left_pad(prompts, model.layout.pad_id, device)
    allowed_t = torch.as_tensor(allowed, dtype=torch.bool, device=device)
    B = input_ids.shape[0]
    finished = torch.zeros(B, dtype=torch.bool, device=device)
    generated: list[torch.Tensor] = []
    logprobs: list[torch.Tensor] = []
    costs_t = None if costs is None else torch.as_tensor(costs, dtype=torch.long, device=device)
    spent = torch.zeros(B, dtype=torch.long, device=device)
    step_ids, step_pos, cache = input_ids, position_ids, None
    visual = model.layout.ranges["visual"]
    visual_before = torch.zeros(B, dtype=torch.long, device=device)  # visual tokens already cached
    for step in range(max_new_tokens):
        if use_cache:
            step_images = (images, image_mask) if step == 0 else (None, None)
            hidden, cache = model.hidden_states(step_ids, attention_mask, step_pos, cache, use_cache=True,
                                                visual_before=visual_before, images=step_images[0],
                                                image_mask=step_images[1])
            visual_before = visual_before + ((step_ids >= visual.start) & (step_ids < visual.stop)).sum(1)
        else:
            hidden, _ = model.hidden_states(input_ids, attention_mask, position_ids, images=images, image_mask=image_mask)
        row_allowed = allowed_t.expand(B, -1)
        if costs_t is not None:
            left = budget - spent  # (B,)
            row_allowed = row_allowed & (costs_t <= left[:, None])  # a new (B, V) tensor
            if stop_id is not None:
                row_allowed[:, stop_id] = left == 0
        logits = model.lm_head(hidden[:, -1]).float().masked_fill(~row_allowed, float("-inf"))  # (B, V)
        if temperature > 0:
            probs = torch.softmax(logits / temperature, dim=-1)
            next_ids = torch.multinomial(probs, 1, generator=generator).squeeze(1)
        else:
            next_ids = logits.argmax(-1)
        if stop_id is not None:
            next_ids = torch.where(finished, torch.full_like(next_ids, stop_id), next_ids)
            finished |= next_ids == stop_id
        if costs_t is not None:
            spent = spent + costs_t[next_ids]
        generated.append(next_ids)
        logprobs.append(torch.log_softmax(logits, dim=-1).gather(1, next_ids.unsqueeze(1)).squeeze(1))
        if stop_id is not None and finished.all():
            break
        step_ids = next_ids.unsqueeze(1)  # (B, 1)
        step_pos = position_ids[:, -1:] + 1
        input_ids = torch.cat([input_ids, step_ids], dim=1)
        position_ids = torch.cat([position_ids, step_pos], dim=1)
        attention_mask = torch.cat([attention_mask, attention_mask.new_ones(B, 1)], dim=1)
    if not generated:
        return input_ids.new_zeros(B, 0), torch.zeros(B, 0, device=device), finished
    return torch.stack(generated, dim=1), torch.stack(logprobs, dim=1), finished


def _check_last(prompts: list[list[int]], token_id: int, name: str) -> None:
    bad = [i for i, p in enumerate(prompts) if not p or p[-1] != token_id]
    if bad:
        raise ValueError(f"prompts {bad[:5]} do not end with {name!r}")


def generate_action_chunks(
    model: VLADecoder,
    prompts: list[list[int]],
    max_new_tokens: int,
    temperature: float = 0.0,
    generator: torch.Generator | None = None,
    use_cache: bool = True,
    token_lengths: np.ndarray | None = None,
    n_coefficients: int = 0,
    images: torch.Tensor | None = None,
    image_mask: torch.Tensor | None = None,
) -> GeneratedTokens:
    """One FAST chunk per prompt (each ending in ``boa``), decoded until ``eoa`` or the limit.

    With ``token_lengths`` (`FastTokenizer.token_lengths`) every chunk holds exactly
    ``n_coefficients`` coefficients; give ``max_new_tokens >= n_coefficients + 1``.
    ``images``/``image_mask``: the prompts' observed keyframes, for ``visual_features="conv"``.
    """
    layout = model.layout
    _check_last(prompts, layout.boa_id, "boa")
    allowed = layout.allowed_mask(("action",), ("eoa",))
    costs = None
    if token_lengths is not None:
        if n_coefficients < 1 or max_new_tokens < n_coefficients + 1:
            raise ValueError(f"n_coefficients={n_coefficients} must be >= 1 and max_new_tokens={max_new_tokens} "
                             f"at least n_coefficients + 1")
        actions = layout.ranges["action"]
        costs = np.zeros(layout.size, dtype=np.int64)
        costs[actions.start : actions.start + len(token_lengths)] = token_lengths
    tokens, logprobs, finished = constrained_decode(
        model, prompts, allowed, max_new_tokens, layout.eoa_id, temperature, generator, use_cache, costs, n_coefficients,
        images, image_mask,
    )
    chunks, scores = [], []
    for row, lp in zip(tokens.tolist(), logprobs.tolist()):
        n = row.index(layout.eoa_id) if layout.eoa_id in row else len(row)
        chunks.append(layout.to_local("action", row[:n]).tolist())
        scores.append(lp[:n])
    return GeneratedTokens(chunks, finished.tolist(), scores)


def generate_visual_tokens(
    model: VLADecoder,
    prompts: list[list[int]],
    n_tokens: int,
    temperature: float = 0.0,
    generator: torch.Generator | None = None,
    use_cache: bool = True,
) -> GeneratedTokens:
    """Exactly ``n_tokens`` VQ codes per prompt (each ending in ``boi``), e.g. the predicted
    future frame after ``bos T boi v1 eoi Q boi``."""
    layout = model.layout
    _check_last(prompts, layout.boi_id, "boi")
    allowed = layout.allowed_mask(("visual",))
    tokens, logprobs, _ = constrained_decode(
        model, prompts, allowed, n_tokens, None, temperature, generator, use_cache
    )
    frames = [layout.to_local("visual", row).tolist() for row in tokens.tolist()]
    return GeneratedTokens(frames, [True] * len(frames), logprobs.tolist())


@torch.no_grad()
def last_hidden_states(model: VLADecoder, prompts: list[list[int]], images: torch.Tensor | None = None) -> torch.Tensor:
    """``(B, H)`` final hidden state at each prompt's last token (prompts left-padded together);
    ``images (B, K, 3, H, W)``: the prompts' observed images, for ``visual_features="conv"``."""
    input_ids, attention_mask, position_ids = left_pad(prompts, model.layout.pad_id, model.motion_query.device)
    hidden, _ = model.hidden_states(input_ids, attention_mask, position_ids, images=images)
    return hidden[:, -1]


@torch.no_grad()
def predict_latent(model: VLADecoder, prompts: list[list[int]]) -> torch.Tensor:
    """ẑ ``(B, latent_dim)`` for prompts ending in Q (e.g. ``seq.input_ids[: seq.q_position + 1]``)."""
    _check_last(prompts, model.layout.motion_query_id, "motion_query")
    return model.latent_head(last_hidden_states(model, prompts))
