"""Configuration of the unified VLA decoder (paper §3.1, §3.3, §3.4, Implementation Details).

`VLAConfig` is what `VLADecoder` is built from: a `BackboneConfig` (a causal LM from
`transformers`, built from sizes or loaded from a local checkpoint), the motion-query / latent
head sizes, and the loss weights. Field names are the config keys.

Loss weights per stage, in the paper's notation:

- pre-training (§3.3): ``L = ‖ẑ_m − z_m‖² + Σ_{x∈{1,f}} CE(v_x)``
  → ``latent_weight=1``, ``group_weights={visual_first: 1, visual_future: 1}``;
- co-fine-tuning (§3.4): ``L = Σ_j CE(A_j) + λ1 ‖ẑ_m − z_m‖² + λ2 Σ_j CE(ṽ_j)``
  → ``latent_weight=λ1``, ``group_weights={action: 1, visual_first: λ2, visual_future: λ2}``
  (ṽ_1 is the ``visual_first`` group and ṽ_2..ṽ_N the ``visual_future`` group, see
  `sequences.build_finetune`);
- latent-action baselines (LAPA / villa-X style): ``{latent_action: 1}``.

A group missing from ``group_weights`` has weight 0; a weight of 0 skips that term entirely.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from cowvla.models.pretrained import ANY_VALUE
from cowvla.tokenizers.vocab import VocabLayout

# Loss group ids used in ``batch["loss_groups"]``: the index in this tuple. 0 = unsupervised.
LOSS_GROUPS = ("none", "visual_first", "visual_future", "action", "latent_action")
ARCHS = ("llama", "qwen2")
DTYPES = ("float32", "bfloat16", "float16", "auto")
VISUAL_FEATURES = ("none", "conv")


def loss_group_id(name: str) -> int:
    if name not in LOSS_GROUPS[1:]:
        raise KeyError(f"unknown loss group {name!r}; expected one of {LOSS_GROUPS[1:]}")
    return LOSS_GROUPS.index(name)


@dataclass
class BackboneConfig:
    """The causal LM under the decoder.

    Parameters:
        arch: ``"llama"`` or ``"qwen2"``: which `transformers` config class the sizes build.
        hidden_size: model width (also the size of the motion query Q, D_Q in §3.1).
        num_layers: number of transformer blocks.
        num_heads: attention heads.
        num_kv_heads: key/value heads (grouped-query attention when < ``num_heads``).
        intermediate_size: width of the SwiGLU MLP.
        max_position_embeddings: longest sequence the rotary embedding is set up for.
        rope_theta: rotary base.
        rms_norm_eps: epsilon of the RMSNorm layers.
        initializer_range: std of the backbone's normal initialisation.
        attention_dropout: dropout on attention probabilities.
        tie_word_embeddings: share the input embedding and the LM head.
        pretrained: local path of any `transformers` causal-LM checkpoint. When set, every size
            above is ignored: the checkpoint is loaded with ``AutoModelForCausalLM.from_pretrained``
            and its token embeddings are resized to the vocabulary layout.
        dtype: parameter dtype of the whole decoder (``"float32"``, ``"bfloat16"``,
            ``"float16"``), or ``"auto"`` with ``pretrained`` for the checkpoint's own dtype.
            Keep float32 and use autocast for bf16 compute (no CPU has fast bf16 here).
        pretrained_text_rows: with ``pretrained``, copy the checkpoint's embedding rows
            ``0..n-1`` onto the layout's text range (``n = min(text_size, checkpoint vocab)``),
            so a checkpoint whose tokenizer is the instruction tokenizer keeps its text
            embeddings although the layout puts special tokens first. The other rows get the
            mean-resizing initialisation of ``resize_token_embeddings``.
    """

    arch: str = "llama"
    hidden_size: int = 128
    num_layers: int = 4
    num_heads: int = 4
    num_kv_heads: int = 4
    intermediate_size: int = 256
    max_position_embeddings: int = 1024
    rope_theta: float = 10000.0
    rms_norm_eps: float = 1e-6
    initializer_range: float = 0.02
    attention_dropout: float = 0.0
    tie_word_embeddings: bool = False
    pretrained: str | None = None
    dtype: str = "float32"
    pretrained_text_rows: bool = True

    def __post_init__(self) -> None:
        if self.arch not in ARCHS:
            raise ValueError(f"backbone.arch must be one of {ARCHS}, got {self.arch!r}")
        if self.dtype not in DTYPES or (self.dtype == "auto" and self.pretrained is None):
            raise ValueError(
                f"backbone.dtype must be one of {DTYPES} ('auto' only with pretrained), got {self.dtype!r}"
            )
        if self.hidden_size % self.num_heads:
            raise ValueError(
                f"backbone.hidden_size ({self.hidden_size}) must be divisible by num_heads ({self.num_heads})"
            )
        if self.num_heads % self.num_kv_heads:
            raise ValueError(
                f"backbone.num_heads ({self.num_heads}) must be divisible by num_kv_heads ({self.num_kv_heads})"
            )


@dataclass
class VLAConfig:
    """The VLA decoder: backbone, motion query, latent head and loss weights.

    Parameters:
        backbone: the causal LM (`BackboneConfig`).
        latent_dim: size of the latent target predicted at Q (D_m = 1792 in the paper; the
            size of z_s, Wan z, … for the other latent sources).
        latent_head_hidden: width of the hidden layers of the MLP on Q's final hidden state.
        latent_head_depth: number of linear layers of that MLP (1 = a single linear map).
        query_init_std: std of the normal initialisation of the motion query Q.
        latent_weight: weight of ‖ẑ − z‖² (1 in pre-training, λ1 in co-fine-tuning); 0 skips
            the latent head.
        group_weights: loss group name → weight of that group's mean cross-entropy.
        cell_embedding: add a learned embedding of its grid cell (raster index inside its
            image) to every visual token. Rotary positions only enter attention scores, so
            without it a visual token's hidden state does not say where in the frame it is;
            a policy that must head for an object needs exactly that. The paper is silent;
            the small presets turn it on (docs/reference.md, "Choices where the paper is silent"),
            ``paper`` off.
        image_tokens: visual tokens per image (the VQ grid); set by the stage from the
            tokenizer, needed when ``cell_embedding`` is on.
        visual_features: ``"none"`` (the paper: VQ ids only) or ``"conv"``: a convolutional
            stem adds a continuous feature of its cell to every visual token of an observed
            image (see `visual_features.ConvStem`).
        visual_feature_width: channels of the stem's first convolution.
        image_size: input frame size, needed with ``visual_features="conv"``.
        chunk_dim: values of one action chunk (l_a × A); with ``chunk_weight > 0`` an MLP on
            the final hidden state at every ``boa`` regresses its chunk's continuous actions.
            Set by the co-fine-tuning stage; 0 builds no chunk head.
        chunk_weight: weight of that head's mean L1 error (0: off, as in the paper).
    """

    # Fields earlier versions saved (see `cowvla.models.pretrained`): the stem's keypoints and
    # its instruction FiLM, switches that are gone.
    RETIRED: ClassVar[dict[str, Any]] = {"visual_keypoints": ANY_VALUE, "visual_film": False}

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    latent_dim: int = 64
    latent_head_hidden: int = 256
    latent_head_depth: int = 2
    query_init_std: float = 0.02
    latent_weight: float = 1.0
    group_weights: dict[str, float] = field(
        default_factory=lambda: {"visual_first": 1.0, "visual_future": 1.0}
    )
    cell_embedding: bool = True
    image_tokens: int = 0
    visual_features: str = "none"
    visual_feature_width: int = 16
    image_size: int = 0
    chunk_dim: int = 0
    chunk_weight: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.backbone, Mapping):  # built from a plain mapping (YAML)
            self.backbone = BackboneConfig(**self.backbone)
        self.group_weights = dict(self.group_weights)
        for name, weight in self.group_weights.items():
            loss_group_id(name)
            if weight < 0:
                raise ValueError(f"group_weights[{name!r}] must be >= 0, got {weight}")
        if self.latent_weight < 0:
            raise ValueError(f"latent_weight must be >= 0, got {self.latent_weight}")
        if self.chunk_weight < 0 or (self.chunk_weight > 0 and self.chunk_dim < 1):
            raise ValueError(f"chunk_weight={self.chunk_weight} needs chunk_dim >= 1 (got {self.chunk_dim}) and must be >= 0")
        if self.latent_head_depth < 1:
            raise ValueError(f"latent_head_depth must be >= 1, got {self.latent_head_depth}")
        if self.visual_features not in VISUAL_FEATURES:
            raise ValueError(f"visual_features must be one of {VISUAL_FEATURES}, got {self.visual_features!r}")


def paper_layout() -> VocabLayout:
    """Vocabulary at the paper's scale: Emu3's text vocabulary (the Qwen tokenizer, 151,643
    ids) and its 32,768-code VQ tokenizer, plus a 1,024-token FAST vocabulary of its own range
    (185,443 ids in all; Emu3's own vocabulary has 184,622)."""
    return VocabLayout(text_size=151_643, visual_size=32_768, action_size=1_024, latent_action_size=0)
