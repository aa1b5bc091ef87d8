"""The unified autoregressive VLA decoder with a learnable motion query (paper §3.1, §3.3, §3.4).

A causal LM from `transformers` reads one id space (specials, text, visual codes, FAST action
tokens, latent-action codes; see `cowvla.tokenizers.vocab.VocabLayout`). The motion query Q is
a learnable vector that *replaces* the input embedding wherever the id is ``motion_query``;
an MLP on Q's final hidden state predicts the latent target ẑ (z_m in the paper, or z_s / a
Wan latent for the ablations). Causal attention alone keeps Q from seeing what follows it.

Objective (eqs. in §3.3 and §3.4), one weighted sum for every stage:

    L = latent_weight · ‖ẑ − z‖² + Σ_g group_weights[g] · CE_g [+ chunk_weight · L1_chunk]

where CE_g is the mean next-token cross-entropy over the labelled positions of loss group g
(``visual_first``, ``visual_future``, ``action``, ``latent_action``) in the batch, and ‖ẑ − z‖²
is the mean squared error over the D latent dimensions, averaged over rows with a target. The
paper writes a squared L2 norm; with D_m = 1792 its sum would outweigh the CE terms by three
orders of magnitude, and with standardised targets the per-dimension mean starts near 1 like
the CE terms do, so λ1 keeps the paper's meaning of a relative weight. L1_chunk (not in the
paper, off unless ``chunk_weight > 0``) is the mean absolute error of an MLP on the final hidden
state at each ``boa`` regressing that chunk's continuous actions: a dense target beside the FAST
cross-entropy that shapes the trunk; actions are still decoded as FAST tokens. Terms of weight 0 are
not computed: the LM head is applied only at positions of groups with a positive weight.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import torch
import torch.nn.functional as F
from torch import nn
from transformers import AutoModelForCausalLM, LlamaConfig, Qwen2Config, PreTrainedModel

from cowvla.models.pretrained import Pretrained
from cowvla.models.vla.config import LOSS_GROUPS, BackboneConfig, VLAConfig
from cowvla.models.vla.visual_features import ConvStem
from cowvla.tokenizers.vocab import VocabLayout

IGNORE_INDEX = -100
_CONFIG_CLASSES = {"llama": LlamaConfig, "qwen2": Qwen2Config}


@dataclass
class VLAOutput:
    """Result of `VLADecoder.forward`.

    Attributes:
        loss: scalar total loss (0 when no term is active).
        metrics: ``loss/total``, ``loss/latent``, ``loss/<group>_ce`` for every active group,
            ``acc/action`` (teacher-forced next-token accuracy over action positions, argmax
            restricted to action ids + eoa as in constrained decoding) and ``acc/action_first``
            (the same over the first token of each chunk, i.e. the token after ``boa``).
        z_hat: ``(B, latent_dim)`` latent predicted at Q; zeros in rows without Q; ``None`` when
            ``latent_weight`` is 0 or no row has a Q.
        logits: ``(B, L, V)`` full next-token logits, only when ``forward(..., return_logits=True)``.
    """

    loss: torch.Tensor
    metrics: dict[str, float]
    z_hat: torch.Tensor | None
    logits: torch.Tensor | None = None


class LatentHead(nn.Module):
    """MLP from Q's final hidden state to ẑ (§3.1: "fed into an MLP to predict ẑ_m")."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int, depth: int):
        super().__init__()
        dims = [in_dim] + [hidden] * (depth - 1) + [out_dim]
        layers: list[nn.Module] = []
        for i, (d_in, d_out) in enumerate(zip(dims[:-1], dims[1:])):
            if i:
                layers.append(nn.GELU())
            layers.append(nn.Linear(d_in, d_out))
        self.net = nn.Sequential(*layers)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return self.net(h)


def build_backbone(config: BackboneConfig, layout: VocabLayout) -> PreTrainedModel:
    """A causal LM over ``layout.size`` ids: built from sizes, or loaded from ``config.pretrained``."""
    if config.pretrained is None:
        hf_config = _CONFIG_CLASSES[config.arch](
            vocab_size=layout.size,
            hidden_size=config.hidden_size,
            num_hidden_layers=config.num_layers,
            num_attention_heads=config.num_heads,
            num_key_value_heads=config.num_kv_heads,
            intermediate_size=config.intermediate_size,
            max_position_embeddings=config.max_position_embeddings,
            rope_parameters={"rope_type": "default", "rope_theta": config.rope_theta},
            rms_norm_eps=config.rms_norm_eps,
            initializer_range=config.initializer_range,
            attention_dropout=config.attention_dropout,
            tie_word_embeddings=config.tie_word_embeddings,
            pad_token_id=layout.pad_id,
            bos_token_id=layout.bos_id,
            eos_token_id=layout.eos_id,
        )
        return AutoModelForCausalLM.from_config(hf_config, dtype=getattr(torch, config.dtype))

    dtype = config.dtype if config.dtype == "auto" else getattr(torch, config.dtype)
    lm = AutoModelForCausalLM.from_pretrained(config.pretrained, dtype=dtype)
    n = min(layout.ranges["text"].size, lm.get_input_embeddings().weight.shape[0])
    old_rows = [t.weight.detach()[:n].clone() for t in _embedding_tables(lm)]
    lm.resize_token_embeddings(layout.size)
    if config.pretrained_text_rows:
        start = layout.ranges["text"].start
        with torch.no_grad():
            for table, rows in zip(_embedding_tables(lm), old_rows):
                table.weight[start : start + n] = rows
    return lm


def _embedding_tables(lm: PreTrainedModel) -> list[nn.Module]:
    """The input embedding and, when untied, the LM head: the tables indexed by token id."""
    if lm.config.tie_word_embeddings:
        return [lm.get_input_embeddings()]
    return [lm.get_input_embeddings(), lm.get_output_embeddings()]


class VLADecoder(Pretrained, nn.Module):
    """Causal LM + motion query Q + latent head.

    Parameters:
        config: `VLAConfig` (backbone, latent head, loss weights).
        layout: the vocabulary layout every id comes from.

    The batch given to `forward` is a dict of tensors (see `sequences.collate`):
    ``input_ids (B, L) long``, ``attention_mask (B, L)``, ``labels (B, L) long`` (the target id
    at supervised positions, ``-100`` elsewhere; position t is predicted from position t − 1),
    ``loss_groups (B, L) long`` (index into ``LOSS_GROUPS``), and, when ``latent_weight > 0``
    and a row holds Q, ``latent_target (B, D) float`` with ``latent_mask (B,) bool``; with
    ``visual_features="conv"``, ``images (B, K, 3, H, W)`` and ``image_mask (B, K)``, the
    pixels of each row's first K (observed) images (see `embed`); with ``chunk_weight > 0``,
    ``chunk_target (B, N, chunk_dim) float``, the continuous actions of each row's N chunks.
    """

    config_class = VLAConfig

    def pretrained_extra(self) -> dict:
        return {"layout": self.layout.to_dict()}

    @classmethod
    def from_saved(cls, saved: dict) -> "VLADecoder":
        return cls(VLAConfig(**saved["config"]), VocabLayout.from_dict(saved["layout"]))

    def __init__(self, config: VLAConfig, layout: VocabLayout):
        super().__init__()
        self.config = config
        self.layout = layout
        self.lm = build_backbone(config.backbone, layout)
        hidden, dtype = self.lm.config.hidden_size, self.lm.dtype
        self.motion_query = nn.Parameter(torch.empty(hidden, dtype=dtype))
        nn.init.normal_(self.motion_query, std=config.query_init_std)
        head = LatentHead(hidden, config.latent_head_hidden, config.latent_dim, config.latent_head_depth)
        self.latent_head = head.to(dtype)
        self.chunk_head = None
        if config.chunk_dim > 0:
            self.chunk_head = LatentHead(hidden, config.latent_head_hidden, config.chunk_dim, 2).to(dtype)
        action_mask = torch.from_numpy(layout.allowed_mask(("action",), ("eoa",)))
        self.register_buffer("action_mask", action_mask, persistent=False)
        self.cell_embedding = None
        if config.cell_embedding:
            if config.image_tokens < 1:
                raise ValueError(f"cell_embedding needs image_tokens >= 1 (visual tokens per image), got {config.image_tokens}")
            self.cell_embedding = nn.Embedding(config.image_tokens, hidden, dtype=dtype)
            nn.init.normal_(self.cell_embedding.weight, std=self.lm.config.initializer_range)
        self.visual_stem = None
        if config.visual_features != "none":
            grid = math.isqrt(config.image_tokens)
            if grid * grid != config.image_tokens or config.image_size < 1:
                raise ValueError(f"visual_features={config.visual_features} needs a square VQ grid and image_size >= 1, got "
                                 f"image_tokens={config.image_tokens}, image_size={config.image_size}")
            self.visual_stem = ConvStem(config.image_size, grid, config.visual_feature_width, hidden).to(dtype)

    # Building blocks (also used by `generation`) ------------------------------------------
    @property
    def lm_head(self) -> nn.Module:
        return self.lm.get_output_embeddings()

    def embed(self, input_ids: torch.Tensor, visual_before: torch.Tensor | None = None,
              images: torch.Tensor | None = None, image_mask: torch.Tensor | None = None) -> torch.Tensor:
        """Token embeddings ``(B, L, H)`` with Q substituted at ``motion_query`` positions and,
        with ``cell_embedding``, each visual token's grid-cell embedding added.

        ``visual_before (B,)`` counts the visual tokens that precede ``input_ids`` in their
        sequences (cached decoding feeds only the new tokens); ``None`` means none.
        ``images (B, K, 3, H, W)`` in [-1, 1] are the pixels of each sequence's first K images
        (with ``image_mask (B, K)`` marking the real ones): with ``visual_features="conv"`` their
        visual tokens get the stem's cell features added. Without images nothing is added.
        """
        embeds = self.lm.get_input_embeddings()(input_ids)
        is_q = (input_ids == self.layout.motion_query_id).unsqueeze(-1)  # (B, L, 1)
        embeds = torch.where(is_q, self.motion_query, embeds)
        use_stem = self.visual_stem is not None and images is not None
        if self.cell_embedding is None and not use_stem:
            return embeds
        visual = self.layout.ranges["visual"]
        is_visual = (input_ids >= visual.start) & (input_ids < visual.stop)
        # Every image is exactly image_tokens codes in raster order, so a code's cell is its
        # running count of visual tokens modulo the grid size, and its image the quotient.
        count = is_visual.long().cumsum(1) - 1
        if visual_before is not None:
            count = count + visual_before.unsqueeze(1)
        count = count.clamp(min=0)
        if self.cell_embedding is not None:
            cells = self.cell_embedding(count % self.config.image_tokens)  # (B, L, H)
            embeds = embeds + cells * is_visual.unsqueeze(-1)
        if use_stem:
            embeds = embeds + self._image_features(images, image_mask, count, is_visual)
        return embeds

    def _image_features(self, images, image_mask, count, is_visual) -> torch.Tensor:
        """``(B, L, H)``: the stem feature of each visual token's cell, zero where none applies."""
        B, K = images.shape[:2]
        T = self.config.image_tokens
        frames = images.flatten(0, 1).to(self.motion_query.dtype)
        feats = self.visual_stem(frames).reshape(B, K * T, -1)
        if image_mask is None:
            image_mask = torch.ones(B, K, dtype=torch.bool, device=images.device)
        image = count // T  # (B, L) which image of the sequence a visual token belongs to
        valid = is_visual & (image < K) & image_mask.gather(1, image.clamp(max=K - 1))
        gathered = feats.gather(1, count.clamp(max=K * T - 1).unsqueeze(-1).expand(-1, -1, feats.shape[-1]))
        return gathered * valid.unsqueeze(-1)

    def hidden_states(
        self,
        input_ids: torch.Tensor,
        attention_mask: torch.Tensor,
        position_ids: torch.Tensor | None = None,
        cache=None,
        use_cache: bool = False,
        visual_before: torch.Tensor | None = None,
        images: torch.Tensor | None = None,
        image_mask: torch.Tensor | None = None,
    ):
        """Final hidden states ``(B, L, H)`` and the KV cache (``None`` unless ``use_cache``).

        ``cache`` is a `transformers` KV cache (``past_key_values`` in older releases); with it,
        ``input_ids`` are only the new tokens while ``attention_mask`` covers past and new ones,
        and ``visual_before`` counts the visual tokens already in the cache (see `embed`, also
        for ``images`` and ``image_mask``).
        """
        out = self.lm.base_model(
            inputs_embeds=self.embed(input_ids, visual_before, images, image_mask),
            attention_mask=attention_mask,
            position_ids=position_ids,
            cache=cache,
            use_cache=use_cache,
        )
        return out.last_hidden_state, (out.cache if use_cache else None)

    def num_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    # Training ------------------------------------------------------------------------------
    def forward(self, batch: dict[str, torch.Tensor], return_logits: bool = False) -> VLAOutput:
        input_ids = batch["input_ids"]
        hidden, _ = self.hidden_states(input_ids, batch["attention_mask"], images=batch.get("images"),
                                       image_mask=batch.get("image_mask"))  # (B, L, H)
        metrics: dict[str, float] = {}
        loss = self._token_losses(hidden, input_ids, batch["labels"], batch["loss_groups"], metrics)
        z_hat = None
        if self.config.latent_weight > 0:
            z_hat, latent_loss = self._latent_loss(hidden, input_ids, batch)
            if latent_loss is not None:
                metrics["loss/latent"] = latent_loss.item()
                loss = loss + self.config.latent_weight * latent_loss
        if self.chunk_head is not None and self.config.chunk_weight > 0 and "chunk_target" in batch:
            chunk_loss = self._chunk_loss(hidden, input_ids, batch["chunk_target"])
            metrics["loss/chunk_l1"] = chunk_loss.item()
            loss = loss + self.config.chunk_weight * chunk_loss
        metrics["loss/total"] = loss.item()
        logits = self.lm_head(hidden) if return_logits else None
        return VLAOutput(loss=loss, metrics=metrics, z_hat=z_hat, logits=logits)

    def _token_losses(self, hidden, input_ids, labels, groups, metrics) -> torch.Tensor:
        """Σ_g w_g · mean CE over group g, computing logits only where w_g > 0."""
        weights = [0.0] + [self.config.group_weights.get(name, 0.0) for name in LOSS_GROUPS[1:]]
        positive = torch.tensor([w > 0 for w in weights], device=hidden.device)
        target, group, prev = labels[:, 1:], groups[:, 1:], input_ids[:, :-1]  # shift: t-1 predicts t
        active = (target != IGNORE_INDEX) & positive[group]  # (B, L-1)
        loss = hidden.new_zeros((), dtype=torch.float32)
        if not active.any():
            return loss
        logits = self.lm_head(hidden[:, :-1][active]).float()  # (N, V)
        target, group, prev = target[active], group[active], prev[active]  # (N,)
        ce = F.cross_entropy(logits, target, reduction="none")
        for gid, name in enumerate(LOSS_GROUPS[1:], start=1):
            sel = group == gid
            if weights[gid] == 0 or not sel.any():
                continue
            term = ce[sel].mean()
            metrics[f"loss/{name}_ce"] = term.item()
            loss = loss + weights[gid] * term
            if name == "action":
                pred = logits[sel].masked_fill(~self.action_mask, float("-inf")).argmax(-1)
                correct = (pred == target[sel]).float()
                metrics["acc/action"] = correct.mean().item()
                first = prev[sel] == self.layout.boa_id
                if first.any():
                    metrics["acc/action_first"] = correct[first].mean().item()
        return loss

    def chunks_at_boa(self, hidden: torch.Tensor, input_ids: torch.Tensor) -> torch.Tensor:
        """``(n, chunk_dim)``: the chunk head's regression at every ``boa`` of the batch, in row-major order."""
        return self.chunk_head(hidden[input_ids == self.layout.boa_id])

    def _chunk_loss(self, hidden, input_ids, target) -> torch.Tensor:
        """Mean L1 between each chunk and its regression at its ``boa``; ``target (B, N, chunk_dim)``
        holds row b's chunks in sequence order (every row has N of them)."""
        pred = self.chunks_at_boa(hidden, input_ids)  # (B·N, chunk_dim)
        if pred.shape[0] != target.shape[0] * target.shape[1]:
            raise ValueError(f"{pred.shape[0]} boa tokens in the batch for {tuple(target.shape[:2])} chunk targets")
        return (pred.float() - target.flatten(0, 1).float()).abs().mean()

    def _latent_loss(self, hidden, input_ids, batch):
        """ẑ at Q for every row (zeros where there is no Q) and the masked MSE, §3.3 / §3.4."""
        is_q = input_ids == self.layout.motion_query_id  # (B, L)
        counts = is_q.sum(1)
        if (counts > 1).any():
            raise ValueError(f"each row may hold at most one motion query, got counts {counts.tolist()}")
        has_q = counts == 1
        mask = batch["latent_mask"].bool() if "latent_target" in batch else None
        if mask is not None and (mask & ~has_q).any():
            raise ValueError("latent_mask marks rows that hold no motion query")
        if not has_q.any():
            return None, None
        if mask is None:
            raise KeyError("batch holds a motion query and latent_weight > 0 but has no 'latent_target'")
        rows = torch.arange(input_ids.shape[0], device=input_ids.device)
        z_hat = self.latent_head(hidden[rows, is_q.int().argmax(1)])  # (B, D)
        z_hat = z_hat * has_q.unsqueeze(1)
        if not mask.any():
            return z_hat, None
        mse = (z_hat[mask].float() - batch["latent_target"][mask].float()).pow(2).mean(-1)  # (B',)
        return z_hat, mse.mean()
