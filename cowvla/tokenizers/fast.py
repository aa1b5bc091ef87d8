"""FAST action tokenizer, fitted on the project's own action chunks (Pertsch et al. 2025; paper §3.2).

The hub's pre-trained FAST+ cannot be downloaded here, so the tokenizer is fitted:

    chunk (l_a, A) ─► quantile-normalise to [-1, 1] with q01/q99 (clip outside)
                  ─► orthonormal DCT-II along time, per action dimension
                  ─► × scale, round to integers
                  ─► flatten frequency-major (all dims of coefficient 0, then coefficient 1, ...)
                  ─► shift by the minimum integer ─► one character per integer
                  ─► byte-level BPE (HF ``tokenizers``) ─► local token ids in [0, vocab_size)

Decoding inverts every step. A sequence that does not decode to exactly ``l_a × A`` in-range
coefficients is malformed: ``strict`` decoding raises, relaxed decoding (closed-loop rollouts)
drops bad ids/characters, pads with zero coefficients or truncates, and counts each repair in
``decode_stats`` so it can be logged.

Deviations from the reference FAST: the integer range is not only the one seen in fitting but
everything a clipped chunk can reach (``±round(scale·sqrt(l_a))``), and the initial alphabet is
the byte-level image of that whole range, so held-out chunks always encode; the byte-level
pre-tokenizer runs without its GPT-2 regex, so merges may cross every coefficient (the regex
would split "words" at characters that happen to be whitespace or punctuation).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.fft
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers

# Characters are chr(CHAR_BASE + v) for v in [0, max_token - min_token]. Base 0 as in the
# reference FAST: alphabets under 128 values stay single UTF-8 bytes.
CHAR_BASE = 0
MAX_VALUES = 0xD800  # code points below the UTF-16 surrogates, which are not valid characters


@dataclass
class DecodeStats:
    """Counters of relaxed-decoding repairs, accumulated over calls (see ``reset_decode_stats``)."""

    sequences: int = 0  # sequences decoded
    repaired: int = 0  # sequences that needed any repair
    unknown_ids: int = 0  # ids outside [0, vocab_size), dropped
    bad_chars: int = 0  # characters outside the coefficient alphabet (e.g. broken UTF-8), dropped
    padded: int = 0  # sequences with too few coefficients, padded with zeros
    truncated: int = 0  # sequences with too many coefficients, truncated

    @property
    def repair_rate(self) -> float:
        return self.repaired / self.sequences if self.sequences else 0.0


@dataclass(frozen=True)
class CompressionReport:
    """How well a fitted tokenizer compresses a set of chunks."""

    mean_tokens: float  # mean BPE tokens per chunk
    raw_values: int  # l_a × A values per chunk
    compression_ratio: float  # raw_values / mean_tokens
    max_abs_error: float  # max |decode(encode(x)) − x| in action units, quantile clipping included
    max_abs_rounding_error: float  # the same against x clipped to [q01, q99]: rounding alone


class FastTokenizer:
    """DCT + BPE action tokenizer over chunks of shape ``(l_a, A)``.

    Parameters:
        bpe: the trained HF tokenizer over coefficient characters.
        scale: multiplier of the DCT coefficients before rounding (FAST default 10).
        min_token: smallest representable rounded coefficient (the shift).
        max_token: largest representable rounded coefficient.
        chunk_length: l_a, time steps per chunk.
        action_dim: A, action dimensions.
        q01, q99: per-dimension quantiles mapped to -1 and 1, shape ``(A,)``.
    """

    def __init__(
        self,
        bpe: Tokenizer,
        scale: float,
        min_token: int,
        max_token: int,
        chunk_length: int,
        action_dim: int,
        q01: np.ndarray,
        q99: np.ndarray,
    ):
        self.bpe = bpe
        self.scale = float(scale)
        self.min_token = int(min_token)
        self.max_token = int(max_token)
        self.chunk_length = int(chunk_length)
        self.action_dim = int(action_dim)
        self.q01 = np.asarray(q01, dtype=np.float64).reshape(self.action_dim)
        self.q99 = np.asarray(q99, dtype=np.float64).reshape(self.action_dim)
        if np.any(self.q99 < self.q01):
            raise ValueError(f"q99 must be >= q01 per dimension, got q01={self.q01}, q99={self.q99}")
        self.decode_stats = DecodeStats()

    # Fitting ------------------------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        chunks: np.ndarray,
        vocab_size: int = 1024,
        scale: float = 10.0,
        q01: np.ndarray | None = None,
        q99: np.ndarray | None = None,
        min_frequency: int = 2,
    ) -> "FastTokenizer":
        """Fit quantiles (unless given), the integer range and the BPE merges on ``chunks (N, l_a, A)``.

        ``vocab_size`` is an upper bound: small data may yield fewer merges; read ``vocab_size``
        of the result for the real size. It must be at least the alphabet size (the number of
        distinct byte-level symbols of the representable integer range).
        """
        chunks = _as_chunks(chunks)
        _, chunk_length, action_dim = chunks.shape
        flat = chunks.reshape(-1, action_dim)
        q01 = np.quantile(flat, 0.01, axis=0) if q01 is None else np.asarray(q01, dtype=np.float64)
        q99 = np.quantile(flat, 0.99, axis=0) if q99 is None else np.asarray(q99, dtype=np.float64)

        ints = _quantised_coefficients(_normalise(chunks, q01, q99), scale)  # (N, l_a·A)
        # Clipped inputs bound every orthonormal DCT coefficient by sqrt(l_a) (reached by the DC
        # term of a constant chunk), so the integer range covers any chunk, seen or not.
        reach = int(np.rint(scale * np.sqrt(chunk_length)))
        min_token, max_token = min(int(ints.min()), -reach), max(int(ints.max()), reach)
        if max_token - min_token >= MAX_VALUES:
            raise ValueError(
                f"integers span [{min_token}, {max_token}], too many for one character each; lower scale={scale}"
            )
        texts = ["".join(map(chr, row - min_token + CHAR_BASE)) for row in ints]

        pre = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
        all_values = "".join(chr(CHAR_BASE + v) for v in range(max_token - min_token + 1))
        alphabet = sorted({c for piece, _ in pre.pre_tokenize_str(all_values) for c in piece})
        if vocab_size < len(alphabet):
            raise ValueError(
                f"vocab_size={vocab_size} is smaller than the alphabet ({len(alphabet)} symbols for integers "
                f"[{min_token}, {max_token}]); raise vocab_size or lower scale={scale}"
            )
        bpe = Tokenizer(models.BPE())
        bpe.pre_tokenizer = pre
        bpe.decoder = decoders.ByteLevel()
        trainer = trainers.BpeTrainer(
            vocab_size=vocab_size,
            min_frequency=min_frequency,
            show_progress=False,
            special_tokens=[],
            initial_alphabet=alphabet,
            max_token_length=10_000,
        )
        bpe.train_from_iterator(texts, trainer=trainer)
        ids = sorted(bpe.get_vocab().values())
        if ids != list(range(len(ids))):  # the decoder's action range assumes contiguous ids
            raise RuntimeError("trained BPE vocabulary ids are not contiguous")
        return cls(bpe, scale, min_token, max_token, chunk_length, action_dim, q01, q99)

    @property
    def vocab_size(self) -> int:
        return self.bpe.get_vocab_size()

    @property
    def num_coefficients(self) -> int:
        return self.chunk_length * self.action_dim

    def token_lengths(self) -> np.ndarray | None:
        """``(vocab_size,)`` int: how many DCT coefficients each token id decodes to, so a decoder
        can be held to exactly `num_coefficients` (see `generation.generate_action_chunks`).

        ``None`` when the coefficient alphabet needs multi-byte characters: a byte-level token may
        then end inside a character and has no whole number of coefficients.
        """
        if CHAR_BASE + self.max_token - self.min_token >= 128:
            return None
        # Byte-level vocabulary entries spell one symbol per byte, and every character is one byte.
        return np.array([len(self.bpe.id_to_token(i)) for i in range(self.vocab_size)], dtype=np.int64)

    # Encoding -----------------------------------------------------------------------------
    def encode(self, chunks: np.ndarray) -> list[list[int]]:
        """Token ids (0-based, local to this tokenizer) of each chunk in ``chunks (B, l_a, A)``."""
        chunks = _as_chunks(chunks)
        if chunks.shape[1:] != (self.chunk_length, self.action_dim):
            raise ValueError(f"expected chunks (B, {self.chunk_length}, {self.action_dim}), got {chunks.shape}")
        ints = _quantised_coefficients(_normalise(chunks, self.q01, self.q99), self.scale)
        if ints.size and (ints.min() < self.min_token or ints.max() > self.max_token):
            raise ValueError(
                f"rounded DCT coefficients span [{ints.min()}, {ints.max()}], outside the tokenizer's range "
                f"[{self.min_token}, {self.max_token}]"
            )
        texts = ["".join(map(chr, row - self.min_token + CHAR_BASE)) for row in ints]
        return [enc.ids for enc in self.bpe.encode_batch(texts)]

    # Decoding -----------------------------------------------------------------------------
    def decode(self, ids_list: list[list[int]], strict: bool = True) -> np.ndarray:
        """Actions ``(B, l_a, A)`` from token ids; see the module docstring for ``strict``."""
        coefficients = [self._coefficients(list(ids), strict) for ids in ids_list]
        dct = np.reshape(coefficients, (len(ids_list), self.chunk_length, self.action_dim)) / self.scale
        normalised = scipy.fft.idct(dct, axis=1, norm="ortho")
        return _denormalise(normalised, self.q01, self.q99)

    def reset_decode_stats(self) -> DecodeStats:
        """Return the accumulated repair counters and start new ones."""
        stats, self.decode_stats = self.decode_stats, DecodeStats()
        return stats

    def _coefficients(self, ids: list[int], strict: bool) -> np.ndarray:
        """Integer coefficients (shift undone) of one sequence, validated or repaired."""
        n_values = self.max_token - self.min_token + 1
        stats = self.decode_stats
        stats.sequences += 1
        repaired = False

        unknown = [i for i in ids if not 0 <= i < self.vocab_size]
        if unknown:
            if strict:
                raise ValueError(f"FAST ids {unknown[:5]} are outside the vocabulary [0, {self.vocab_size})")
            stats.unknown_ids += len(unknown)
            ids = [i for i in ids if 0 <= i < self.vocab_size]
            repaired = True

        values = [ord(c) - CHAR_BASE for c in self.bpe.decode(ids)]
        bad = [v for v in values if not 0 <= v < n_values]
        if bad:
            if strict:
                raise ValueError(
                    f"FAST sequence decodes to {len(bad)} characters outside the coefficient alphabet "
                    f"(e.g. code point {bad[0] + CHAR_BASE}; broken multi-byte symbol?)"
                )
            stats.bad_chars += len(bad)
            values = [v for v in values if 0 <= v < n_values]
            repaired = True

        coefficients = np.asarray(values, dtype=np.float64) + self.min_token
        n = self.num_coefficients
        if len(coefficients) != n:
            if strict:
                raise ValueError(
                    f"FAST sequence decodes to {len(coefficients)} DCT coefficients, expected "
                    f"{n} (chunk_length={self.chunk_length} × action_dim={self.action_dim})"
                )
            if len(coefficients) < n:
                stats.padded += 1
                coefficients = np.concatenate([coefficients, np.zeros(n - len(coefficients))])
            else:
                stats.truncated += 1
                coefficients = coefficients[:n]
            repaired = True
        stats.repaired += int(repaired)
        return coefficients

    # Reporting ----------------------------------------------------------------------------
    def compression_report(self, chunks: np.ndarray) -> CompressionReport:
        chunks = _as_chunks(chunks)
        ids = self.encode(chunks)
        recon = self.decode(ids)
        mean_tokens = float(np.mean([len(x) for x in ids]))
        error = float(np.abs(recon - chunks).max())
        rounding = float(np.abs(recon - np.clip(chunks, self.q01, self.q99)).max())
        n = self.num_coefficients
        return CompressionReport(mean_tokens, n, n / mean_tokens, error, rounding)

    # Persistence --------------------------------------------------------------------------
    def save(self, directory: str | Path) -> None:
        """Write ``tokenizer.json`` (the HF BPE) and ``fast.json`` (everything else) to ``directory``."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.bpe.save(str(directory / "tokenizer.json"))
        meta = {
            "scale": self.scale,
            "min_token": self.min_token,
            "max_token": self.max_token,
            "chunk_length": self.chunk_length,
            "action_dim": self.action_dim,
            "q01": self.q01.tolist(),
            "q99": self.q99.tolist(),
            "char_base": CHAR_BASE,
        }
        (directory / "fast.json").write_text(json.dumps(meta, indent=2))

    @classmethod
    def load(cls, directory: str | Path) -> "FastTokenizer":
        directory = Path(directory)
        meta = json.loads((directory / "fast.json").read_text())
        if meta.pop("char_base") != CHAR_BASE:
            raise ValueError(f"{directory} was written with a different character base")
        bpe = Tokenizer.from_file(str(directory / "tokenizer.json"))
        return cls(bpe, **meta)

    def __repr__(self) -> str:
        return (
            f"FastTokenizer(vocab_size={self.vocab_size}, chunk=({self.chunk_length}, {self.action_dim}), "
            f"scale={self.scale}, ints=[{self.min_token}, {self.max_token}])"
        )


def _as_chunks(chunks: np.ndarray) -> np.ndarray:
    chunks = np.asarray(chunks, dtype=np.float64)
    if chunks.ndim != 3:
        raise ValueError(f"expected chunks of shape (N, l_a, A), got {chunks.shape}")
    return chunks


def _normalise(chunks: np.ndarray, q01: np.ndarray, q99: np.ndarray) -> np.ndarray:
    """Map q01 → -1 and q99 → 1 per dimension, clipping outside; a constant dimension
    (q99 == q01, e.g. an unused gripper) maps to 0, so it costs zero coefficients and decodes exactly."""
    half = (q99 - q01) / 2
    scaled = (chunks - (q01 + q99) / 2) / np.where(half > 0, half, 1.0)
    return np.where(half > 0, np.clip(scaled, -1.0, 1.0), 0.0)


def _denormalise(normalised: np.ndarray, q01: np.ndarray, q99: np.ndarray) -> np.ndarray:
    return (q01 + q99) / 2 + normalised * (q99 - q01) / 2


def _quantised_coefficients(normalised: np.ndarray, scale: float) -> np.ndarray:
    """Rounded, scaled DCT-II coefficients flattened frequency-major: (N, l_a, A) → (N, l_a·A)."""
    dct = scipy.fft.dct(normalised, axis=1, norm="ortho")  # (N, l_a, A), coefficient k on axis 1
    return np.rint(dct * scale).astype(np.int64).reshape(len(normalised), -1)
