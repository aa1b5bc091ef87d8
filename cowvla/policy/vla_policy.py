"""The co-fine-tuned decoder as a closed-loop policy (paper §3.4, inference).

Every l_a steps all environments of the batch decide together: the current frame (of every
camera view the decoder was trained on) is VQ-encoded into a keyframe, the prompt ``[T, ṽ…, Q, A…, ṽ_k, boa]`` holds the last N keyframes and the
chunks executed after them (the window of N slides forward), and one FAST chunk per
environment is decoded with constrained decoding (FAST ids, ``eoa``, and exactly l_a × A
coefficients) and a KV cache, then executed open loop. Should a chunk still be malformed (a
tokenizer whose tokens have no whole coefficient count), it is repaired and counted.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

import numpy as np
import torch

from cowvla.data.frames import to_tensor
from cowvla.benchmarks import Observation, TaskSpec
from cowvla.evaluation.policies import OpenLoopChunks
from cowvla.models.vla.decoder import VLADecoder
from cowvla.models.vla.generation import generate_action_chunks
from cowvla.models.vla.sequences import build_action_prompt
from cowvla.models.vq.model import VisualTokenizer
from cowvla.tokenizers.fast import FastTokenizer
from cowvla.tokenizers.text import TextIds


class VLAPolicy(OpenLoopChunks):
    """Policy over a co-fine-tuned decoder and the tokenizers it was trained with.

    Parameters:
        decoder: the co-fine-tuned `VLADecoder` (put in eval mode here).
        visual: the VQ tokenizer of its keyframes.
        fast: the FAST tokenizer of its action chunks.
        text: instruction → text ids.
        n_keyframes, chunk_len: N and l_a of its training windows.
        use_query: whether its sequences hold the motion query Q.
        temperature: 0 for greedy constrained decoding, else sampling temperature.
        seed: seeds the sampling generator.
        frames: observation -> ``(B, V, H, W, 3)`` camera views of a keyframe (the benchmark's
            `Benchmark.frames`); None: the observation's one image.
    """

    def __init__(self, decoder: VLADecoder, visual: VisualTokenizer, fast: FastTokenizer, text: TextIds,
                 n_keyframes: int, chunk_len: int, use_query: bool, temperature: float = 0.0, seed: int = 0,
                 frames: Callable[[Observation], np.ndarray] | None = None):
        self.frames = frames if frames is not None else (lambda obs: obs.image[:, None])
        self.decoder, self.visual, self.fast, self.text = decoder.eval(), visual.eval(), fast, text
        self.device = decoder.motion_query.device
        self.n_keyframes, self.chunk_len, self.use_query = n_keyframes, chunk_len, use_query
        self.temperature = temperature
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        # Chunks are held to exactly l_a x A coefficients when the tokenizer can say what each
        # token spends; otherwise the cap bounds a runaway decode and relaxed decoding repairs.
        self.token_lengths = fast.token_lengths()
        self.max_chunk_tokens = self.fast.num_coefficients + (1 if self.token_lengths is not None else 8)

    def reset(self, tasks: Sequence[TaskSpec]) -> None:
        self.instructions = [self.text(t.instruction) for t in tasks]
        self.keyframes = [deque(maxlen=self.n_keyframes) for _ in tasks]
        self.executed = [deque(maxlen=self.n_keyframes) for _ in tasks]
        self.keyframe_images: deque[torch.Tensor] = deque(maxlen=self.n_keyframes)  # (B, V, 3, H, W) each
        self.clear_chunk()

    @torch.no_grad()
    def keyframe_ids(self, images: np.ndarray) -> np.ndarray:
        """``(B, tokens_per_image)`` VQ codes of uint8 frames ``(B, H, W, 3)``; ``(B, V, t)`` of ``(B, V, H, W, 3)``."""
        flat = images.reshape(-1, *images.shape[-3:])
        ids = self.visual.encode_ids(to_tensor(flat).to(self.device)).cpu().numpy()
        return ids.reshape(*images.shape[:-3], -1)

    @torch.no_grad()
    def act_chunk(self, obs: Observation) -> np.ndarray:
        """``(B, l_a, A)``: every environment's next chunk, decided together on ``obs``."""
        views = self.frames(obs)  # (B, V, H, W, 3)
        ids = self.keyframe_ids(views)  # (B, V, t)
        # All environments of a batch decide together, so their windows hold the same number of keyframes.
        images = None
        if self.decoder.visual_stem is not None:
            self.keyframe_images.append(to_tensor(views).to(self.device))
            images = torch.stack(list(self.keyframe_images), dim=1).flatten(1, 2)  # (B, k·V, 3, H, W)
        prompts = []
        for b in range(len(ids)):
            if len(self.keyframes[b]) == self.n_keyframes:  # slide: drop the oldest keyframe and its chunk
                self.keyframes[b].popleft()
                self.executed[b].popleft()
            self.keyframes[b].append(ids[b])
            prompts.append(build_action_prompt(self.instructions[b], list(self.keyframes[b]), list(self.executed[b]),
                                               self.decoder.layout, use_query=self.use_query).input_ids.tolist())
        out = generate_action_chunks(self.decoder, prompts, self.max_chunk_tokens, self.temperature, self.generator,
                                     token_lengths=self.token_lengths, n_coefficients=self.fast.num_coefficients,
                                     images=images)
        for b, chunk in enumerate(out.local_ids):
            self.executed[b].append(np.asarray(chunk, dtype=np.int64))
        return np.clip(self.fast.decode(out.local_ids, strict=False), -1.0, 1.0).astype(np.float32)

    def reset_decode_stats(self) -> None:
        """Start counting chunks and repairs afresh (they accumulate over every batch until then)."""
        self.fast.reset_decode_stats()

    @property
    def decode_stats(self) -> dict:
        stats = self.fast.decode_stats
        return {"chunks": stats.sequences, "repaired": stats.repaired, "repair_rate": stats.repair_rate}
