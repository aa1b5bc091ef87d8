"""Token sequences of the VLA decoder, one builder per layout (paper §3.1, §3.3, §3.4, Table 3).

Every builder takes *local* ids (text tokenizer ids, VQ codes, FAST tokens, latent-action
codes) and maps them into the shared id space through the `VocabLayout`. Each returns a
`Sequence` whose ``labels`` equal ``input_ids`` at supervised positions and ``-100``
elsewhere (the decoder predicts position t from position t − 1), and whose ``loss_groups``
name the loss term of each supervised position (index into ``LOSS_GROUPS``).

Supervision rule shared by all builders: an image ``boi v… eoi`` is labelled on its visual
tokens and its ``eoi`` (``boi`` is implied by the layout), an action chunk ``boa A… eoa`` on
its FAST tokens and its ``eoa``; ``bos``, the instruction, Q and ``eos`` are never labelled.

Layouts (``[...]`` in the paper's notation, then the ids):

- CoWVLA pre-training ``[T, v1, Q, vf]``: ``bos T boi v1 eoi Q boi vf eoi eos``; the
  ``motion`` variant drops vf: ``bos T boi v1 eoi Q eos``.
- CoWVLA co-fine-tuning ``[T, ṽ1, Q, A1, ṽ2, A2, …, A_N]`` (single Q for the window, §3.4):
  ``bos T boi ṽ1 eoi Q boa A1 eoa boi ṽ2 eoi boa A2 eoa … boa A_N eoa eos``. A keyframe of
  several camera views (LIBERO: third-person, wrist) is one ``boi … eoi`` image per view, in order.
- UniVLA-style world model ``[T, v1, …, v6]`` and CoT-VLA-style ``[T, v1, vf]``:
  ``bos T (boi v_k eoi)… eos``, no Q.
- LAPA / villa-X-style latent actions ``[T, v1, codes]``: ``bos T boi v1 eoi c… eos``, CE on
  the codes only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from cowvla.models.vla.config import loss_group_id
from cowvla.tokenizers.vocab import VocabLayout

IGNORE_INDEX = -100


@dataclass
class Sequence:
    """One token sequence in the shared id space.

    Attributes:
        input_ids: ``(L,)`` int64 global ids.
        labels: ``(L,)`` int64, ``input_ids`` where supervised, ``-100`` elsewhere.
        loss_groups: ``(L,)`` int64 loss group index, 0 where unsupervised.
        q_position: index of the motion query Q, ``None`` when the layout has none.
    """

    input_ids: np.ndarray
    labels: np.ndarray
    loss_groups: np.ndarray
    q_position: int | None

    def __len__(self) -> int:
        return len(self.input_ids)


class _Writer:
    """Appends segments to a sequence, keeping ids and loss groups aligned."""

    def __init__(self, layout: VocabLayout):
        self.layout = layout
        self.ids: list[int] = []
        self.groups: list[int] = []
        self.q_position: int | None = None

    def special(self, name: str, group: int = 0) -> None:
        self.ids.append(self.layout.special(name))
        self.groups.append(group)

    def tokens(self, modality: str, local_ids, group: int = 0) -> None:
        ids = self.layout.to_global(modality, local_ids).tolist()
        self.ids.extend(ids)
        self.groups.extend([group] * len(ids))

    def image(self, visual_ids, group: str | None) -> None:
        if len(visual_ids) == 0:
            raise ValueError("an image needs at least one visual token")
        g = 0 if group is None else loss_group_id(group)
        self.special("boi")
        self.tokens("visual", visual_ids, g)
        self.special("eoi", g)

    def keyframe(self, views_ids, group: str | None) -> None:
        """A keyframe: ``(t,)`` ids of one view, or ``(V, t)`` of V views, one image each."""
        views_ids = np.asarray(views_ids)
        for ids in views_ids if views_ids.ndim == 2 else [views_ids]:
            self.image(ids, group)

    def action(self, fast_ids) -> None:
        g = loss_group_id("action")
        self.special("boa")
        self.tokens("action", fast_ids, g)
        self.special("eoa", g)

    def query(self) -> None:
        self.q_position = len(self.ids)
        self.special("motion_query")

    def build(self) -> Sequence:
        ids = np.asarray(self.ids, dtype=np.int64)
        groups = np.asarray(self.groups, dtype=np.int64)
        labels = np.where(groups > 0, ids, IGNORE_INDEX)
        return Sequence(ids, labels, groups, self.q_position)


def _start(text_ids, layout: VocabLayout) -> _Writer:
    w = _Writer(layout)
    w.special("bos")
    w.tokens("text", text_ids)
    return w


def build_pretrain(text_ids, v1_ids, vf_ids, layout: VocabLayout, use_query: bool = True) -> Sequence:
    """CoWVLA pre-training ``[T, v1, Q, vf]`` (§3.3); ``vf_ids=None`` gives the ``motion`` variant.

    v1 is labelled in group ``visual_first``, vf in ``visual_future``.
    """
    w = _start(text_ids, layout)
    w.image(v1_ids, "visual_first")
    if use_query:
        w.query()
    if vf_ids is not None:
        w.image(vf_ids, "visual_future")
    w.special("eos")
    return w.build()


def _finetune_prefix(text_ids, keyframe_ids, action_ids, layout: VocabLayout, use_query: bool) -> _Writer:
    """``bos T boi ṽ1 eoi [Q] boa A1 eoa boi ṽ2 eoi …`` over ``len(action_ids)`` chunks."""
    w = _start(text_ids, layout)
    for j, frame in enumerate(keyframe_ids):
        w.keyframe(frame, "visual_first" if j == 0 else "visual_future")
        if j == 0 and use_query:
            w.query()
        if j < len(action_ids):
            w.action(action_ids[j])
    return w


def build_finetune(text_ids, keyframe_ids, action_ids, layout: VocabLayout, use_query: bool = True) -> Sequence:
    """CoWVLA co-fine-tuning ``[T, ṽ1, Q, A1, ṽ2, A2, …, ṽN, A_N]`` with one Q (§3.4).

    Parameters:
        keyframe_ids: N keyframes, the first frame of each action chunk: VQ codes ``(t,)``, or
            ``(V, t)`` for V camera views.
        action_ids: N lists of FAST ids, one per chunk.

    Labels: every chunk's FAST tokens + ``eoa`` (group ``action``); every keyframe, as the
    paper's Σ_{j=1..N} CE(ṽ_j): ṽ1 in group ``visual_first`` and ṽ2..ṽN in ``visual_future``,
    so a config can weight the current observation ṽ1 apart from the future keyframes.
    """
    if len(keyframe_ids) != len(action_ids) or not keyframe_ids:
        raise ValueError(
            f"need N >= 1 keyframes and N action chunks, got {len(keyframe_ids)} and {len(action_ids)}"
        )
    w = _finetune_prefix(text_ids, keyframe_ids, action_ids, layout, use_query)
    w.special("eos")
    return w.build()


def build_action_prompt(text_ids, keyframe_ids, action_ids, layout: VocabLayout, use_query: bool = True) -> Sequence:
    """Closed-loop prompt for chunk k = ``len(keyframe_ids)``: the co-fine-tuning prefix
    ``bos T boi ṽ1 eoi Q boa A1 eoa … boi ṽk eoi boa``, ready for `generation.generate_action_chunks`.

    ``action_ids`` are the k − 1 chunks already executed in the window.
    """
    if len(action_ids) != len(keyframe_ids) - 1:
        raise ValueError(
            f"a prompt for chunk k needs k keyframes and k-1 action chunks, "
            f"got {len(keyframe_ids)} and {len(action_ids)}"
        )
    w = _finetune_prefix(text_ids, keyframe_ids, action_ids, layout, use_query)
    w.special("boa")
    return w.build()


def build_multiframe_pretrain(text_ids, frames_ids, layout: VocabLayout) -> Sequence:
    """World-model baselines without Q: UniVLA style ``[T, v1, …, v6]`` (frames ≈1 s apart) or
    CoT-VLA style ``[T, v1, vf]``. CE on every frame: v1 in ``visual_first``, the rest in
    ``visual_future``."""
    if not frames_ids:
        raise ValueError("need at least one frame")
    w = _start(text_ids, layout)
    for k, frame in enumerate(frames_ids):
        w.image(frame, "visual_first" if k == 0 else "visual_future")
    w.special("eos")
    return w.build()


def build_latent_action_pretrain(text_ids, v1_ids, latent_action_ids, layout: VocabLayout) -> Sequence:
    """Latent-action baselines ``[T, v1, codes]``: LAPA style (the codes of one frame pair) or
    villa-X style (the codes of every transition of a clip, flattened in time order). CE on the
    codes only (group ``latent_action``); v1 is context."""
    if len(latent_action_ids) == 0:
        raise ValueError("need at least one latent-action code")
    w = _start(text_ids, layout)
    w.image(v1_ids, None)
    w.tokens("latent_action", latent_action_ids, loss_group_id("latent_action"))
    w.special("eos")
    return w.build()


def collate(
    sequences: list[Sequence], layout: VocabLayout, latent_targets: list[np.ndarray | None] | None = None
) -> dict[str, torch.Tensor]:
    """Right-pad to the longest sequence: the batch dict of `VLADecoder.forward`.

    Returns ``input_ids`` (pads = ``pad``), ``attention_mask`` (1 on tokens), ``labels``
    (``-100`` on pads), ``loss_groups`` (0 on pads), all ``(B, L)``; with ``latent_targets``
    (one ``(D,)`` array or ``None`` per sequence) also ``latent_target (B, D)`` float32 (zeros
    where ``None``) and ``latent_mask (B,)`` bool.
    """
    B, L = len(sequences), max(len(s) for s in sequences)
    input_ids = torch.full((B, L), layout.pad_id, dtype=torch.long)
    attention_mask = torch.zeros((B, L), dtype=torch.long)
    labels = torch.full((B, L), IGNORE_INDEX, dtype=torch.long)
    loss_groups = torch.zeros((B, L), dtype=torch.long)
    for i, s in enumerate(sequences):
        n = len(s)
        input_ids[i, :n] = torch.from_numpy(s.input_ids)
        attention_mask[i, :n] = 1
        labels[i, :n] = torch.from_numpy(s.labels)
        loss_groups[i, :n] = torch.from_numpy(s.loss_groups)
    batch = {"input_ids": input_ids, "attention_mask": attention_mask, "labels": labels, "loss_groups": loss_groups}
    if latent_targets is not None:
        if len(latent_targets) != B:
            raise ValueError(f"got {len(latent_targets)} latent targets for {B} sequences")
        dims = {np.shape(z) for z in latent_targets if z is not None}
        if len(dims) > 1:
            raise ValueError(f"latent targets of different shapes: {sorted(dims)}")
        (D,) = dims.pop() if dims else (0,)
        batch["latent_target"] = torch.zeros((B, D), dtype=torch.float32)
        batch["latent_mask"] = torch.zeros(B, dtype=torch.bool)
        for i, z in enumerate(latent_targets):
            if z is not None:
                batch["latent_target"][i] = torch.as_tensor(z, dtype=torch.float32)
                batch["latent_mask"][i] = True
    return batch
