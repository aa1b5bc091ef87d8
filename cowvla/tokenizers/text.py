"""Instruction text tokenizer: a small lowercase byte-level BPE trained on the task instructions.

The built-in benchmark has a few dozen instructions, so a tokenizer of its own keeps the text
range of the shared vocabulary small. Normalisation folds text into lowercase printable ASCII
(NFKD, accents stripped, whitespace → space, any other character → ``?``), and all 69 of those
characters are in the initial alphabet, so any string, including words and characters never
seen in training, encodes without an unknown token, and the base alphabet costs 69 ids rather
than 256. Special tokens (bos, eos, ...) are not part of it: they live in ``VocabLayout``.
"""

from __future__ import annotations

from pathlib import Path

from tokenizers import Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, trainers

FILENAME = "tokenizer.json"
ALPHABET = "".join(chr(c) for c in range(32, 127) if not chr(c).isupper())  # lowercase printable ASCII


class TextTokenizer:
    """Lowercasing byte-level BPE over instruction strings; ids are 0-based and local."""

    def __init__(self, bpe: Tokenizer):
        self.bpe = bpe

    @classmethod
    def fit(cls, texts: list[str], vocab_size: int = 512, min_frequency: int = 2) -> "TextTokenizer":
        """Train on ``texts``; ``vocab_size`` is an upper bound (at least the alphabet's 69 symbols)."""
        if vocab_size < len(ALPHABET):
            raise ValueError(f"vocab_size={vocab_size} cannot hold the {len(ALPHABET)} alphabet symbols")
        bpe = Tokenizer(models.BPE())
        bpe.normalizer = normalizers.Sequence(
            [
                normalizers.NFKD(),
                normalizers.StripAccents(),
                normalizers.Lowercase(),
                normalizers.Replace(Regex(r"\s"), " "),
                normalizers.Replace(Regex(r"[^ -~]"), "?"),
            ]
        )
        bpe.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True)
        bpe.decoder = decoders.ByteLevel()
        alphabet = sorted({c for piece, _ in bpe.pre_tokenizer.pre_tokenize_str(ALPHABET) for c in piece})
        trainer = trainers.BpeTrainer(
            vocab_size=vocab_size,
            min_frequency=min_frequency,
            show_progress=False,
            special_tokens=[],
            initial_alphabet=alphabet,
        )
        bpe.train_from_iterator(texts, trainer=trainer)
        return cls(bpe)

    @property
    def vocab_size(self) -> int:
        return self.bpe.get_vocab_size()

    def normalise(self, text: str) -> str:
        """The text as the tokenizer sees it; ``decode(encode(t)) == normalise(t)``."""
        return self.bpe.normalizer.normalize_str(text)

    def encode(self, text: str) -> list[int]:
        return self.bpe.encode(text).ids

    def encode_batch(self, texts: list[str]) -> list[list[int]]:
        return [enc.ids for enc in self.bpe.encode_batch(texts)]

    def decode(self, ids: list[int]) -> str:
        bad = [i for i in ids if not 0 <= i < self.vocab_size]
        if bad:
            raise ValueError(f"text ids {bad[:5]} are outside the vocabulary [0, {self.vocab_size})")
        return self.bpe.decode(ids)

    def save(self, directory: str | Path) -> None:
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.bpe.save(str(directory / FILENAME))

    @classmethod
    def load(cls, directory: str | Path) -> "TextTokenizer":
        return cls(Tokenizer.from_file(str(Path(directory) / FILENAME)))

    def __repr__(self) -> str:
        return f"TextTokenizer(vocab_size={self.vocab_size})"


class TextIds:
    """Instruction → text-tokenizer ids, memoised (a split has few distinct instructions)."""

    def __init__(self, tokenizer: TextTokenizer):
        self.tokenizer = tokenizer
        self._cache: dict[str, list[int]] = {}

    def __call__(self, instruction: str) -> list[int]:
        if instruction not in self._cache:
            self._cache[instruction] = self.tokenizer.encode(instruction)
        return self._cache[instruction]
