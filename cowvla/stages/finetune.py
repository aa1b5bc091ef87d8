"""Stage ``finetune``: co-fine-tune on keyframes and action chunks (paper §3.4).

Sequences ``[T, ṽ1, Q, A1, ṽ2, A2, …, ṽN, A_N]`` from the action-labelled ``demos`` split:
N keyframes every l_a steps and the FAST ids of the chunk after each (from the first
``finetune.demos_per_task`` demos of every task when that is set: the data-efficiency sweep). Loss
``Σ CE(A_j) + λ1 ‖ẑ − z(V_1:f)‖² + λ2 Σ CE(ṽ_j)``, where z is the extractor's latent of the
window's N·l_a frames (resampled to f). Starts from the ``pretrain`` artifact unless the
variant has none (``wo_la``) or ``finetune.init_from_pretrain=false``. With
``finetune.curve_every > 0`` the artifact also holds ``learning_curve.csv``: closed-loop success
of the model during training (see `cowvla.policy.learning_curve`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from functools import partial
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig

from cowvla.artifacts import Artifact
from cowvla.benchmarks import Benchmark, get_benchmark
from cowvla.data.frames import SplitFrames, load_split
from cowvla.data.samplers import keyframe_windows
from cowvla.errors import UserError
from cowvla.models.vla.decoder import VLADecoder
from cowvla.models.vla.sequences import build_finetune
from cowvla.policy.learning_curve import CURVE_FILE, LearningCurve
from cowvla.policy.vla_policy import VLAPolicy
from cowvla.stages.base import MODEL_DIR, MODEL_FILES, StageContext, plain
from cowvla.stages.fast import TOKENIZER_DIR, ChunkIds, chunks_at_every_step
from cowvla.stages.latents import NO_TARGET, LatentCache, node
from cowvla.stages.vla_common import (
    VLA_META, VLASetup, batch_maker, build_decoder, layout_for, load_decoder, observed_images, save_decoder,
    text_ids, train_setup, training_metrics,
)
from cowvla.stages.vq import load_tokenizer, load_tokens
from cowvla.tokenizers.fast import FastTokenizer

VERSION = 2  # of what this stage computes: bump it when that changes (it enters the artifact key)


def from_pretrain(cfg: DictConfig) -> bool:
    return cfg.finetune.init_from_pretrain and cfg.pretrain.enabled


def uses_latent(cfg: DictConfig) -> bool:
    ft = cfg.finetune
    return ft.use_query and ft.lambda1 > 0 and cfg.pretrain.target != NO_TARGET


def inputs(cfg: DictConfig) -> list[str]:
    names = ["data", "vq", "fast"]
    if uses_latent(cfg):
        names.append(node("finetune"))
    if from_pretrain(cfg):
        names.append("pretrain")
    return names


def config_slice(cfg: DictConfig) -> dict:
    return {
        "finetune": {**plain(cfg.finetune), "demos_per_task": demo_subset(cfg)},
        "target": cfg.pretrain.target if uses_latent(cfg) else NO_TARGET,
        "vla": plain(cfg.model.vla),
        "layout": layout_for(cfg).to_dict(),
        "lme_frames": cfg.lme.clip_len,
        "from_pretrain": from_pretrain(cfg),
        "seed": cfg.seed,
        "files": MODEL_FILES,
    }


LATENT_SPLIT = "demos"


def latent_span(cfg: DictConfig) -> int:
    return cfg.finetune.n_keyframes * cfg.finetune.chunk_len


def demo_subset(cfg: DictConfig) -> int | None:
    """How many demos of every task co-fine-tuning reads, None for all of them. Asking for as many
    as the benchmark has is all of them, so such a run (the data-efficiency sweep's largest point)
    shares the artifacts of the run that sets no limit."""
    k = cfg.finetune.demos_per_task
    return None if k is None or k >= cfg.benchmark.demos_per_task else k


def window_geometry(cfg: DictConfig) -> dict:
    ft = cfg.finetune
    return {"n_keyframes": ft.n_keyframes, "chunk_len": ft.chunk_len, "stride": ft.window_stride,
            "demos_per_task": demo_subset(cfg)}


def windows(cfg: DictConfig, split: SplitFrames) -> np.ndarray:
    """``(M, 2)`` (episode, t) of every training window: N keyframes l_a steps apart."""
    ft = cfg.finetune
    starts = keyframe_windows(split.dataset, ft.n_keyframes, ft.chunk_len, ft.window_stride)
    k = demo_subset(cfg)
    if k is not None:
        starts = starts[np.isin(starts[:, 0], first_demos_per_task(split.dataset.task_indices, k))]
    return starts


def first_demos_per_task(task_indices: np.ndarray, k: int) -> np.ndarray:
    """Episode indices of the first ``k`` demos of every task (in dataset order)."""
    rank = np.zeros(len(task_indices), dtype=np.int64)
    seen: dict[int, int] = {}
    for e, task in enumerate(task_indices.tolist()):
        rank[e] = seen.get(task, 0)
        seen[task] = rank[e] + 1
    return np.flatnonzero(rank < k)


def setup(ctx: StageContext) -> VLASetup:
    """The decoder (from ``pretrain`` when the variant starts there), the sequences and the
    batches this stage trains on."""
    cfg, ft = ctx.cfg, ctx.cfg.finetune
    layout = layout_for(cfg)
    data_dir = ctx.input_path("data")
    demos = load_split(data_dir / "demos")
    views = get_benchmark(cfg.benchmark).views  # every keyframe holds the VQ ids of each view
    tokens = np.stack([load_tokens(ctx.input_path("vq"), "demos")]
                      + [load_tokens(ctx.input_path("vq"), "demos", v) for v in views[1:]], axis=1)  # (N, V, t)
    chunk_ids = ChunkIds(ctx.input_path("fast"))
    text = text_ids(data_dir)
    starts = windows(cfg, demos)

    sequences = []
    keyframes = demos.rows(starts, np.arange(ft.n_keyframes) * ft.chunk_len)  # (M, N)
    for episode, rows in zip(starts[:, 0], keyframes):
        sequences.append(build_finetune(text(demos.dataset.instructions[episode]), [tokens[i] for i in rows],
                                        [chunk_ids[i] for i in rows], layout, use_query=ft.use_query))
    latents = LatentCache.load(ctx.input_path("latents")).latents if uses_latent(cfg) else None
    group_weights = {"action": 1.0, "visual_first": ft.lambda2, "visual_future": ft.lambda2}
    chunks = None  # (M, N, l_a·A): the continuous chunk after each keyframe, for the chunk head
    if ft.chunk_regression_weight > 0:
        chunks = chunks_at_every_step(demos.dataset, ft.chunk_len)[keyframes].reshape(len(keyframes), ft.n_keyframes, -1)
    model = build_decoder(cfg, layout, _latent_dim(ctx, latents), ft.lambda1 if latents is not None else 0.0,
                          group_weights, chunk_dim=0 if chunks is None else chunks.shape[-1],
                          chunk_weight=ft.chunk_regression_weight)
    if from_pretrain(cfg):
        missing, unexpected = model.load_weights(ctx.input_path("pretrain") / MODEL_DIR, strict=False)
        if unexpected or any(not k.startswith(("latent_head", "chunk_head")) for k in missing):
            raise RuntimeError(f"pretrain checkpoint does not fit the decoder: missing {missing}, unexpected {unexpected}")
    observed = observed_images(cfg, demos, keyframes, views[1:], shift=ft.image_shift)
    return VLASetup(model, sequences, batch_maker(sequences, layout, latents, observed, chunks), ft.optim, "finetune")


def build(ctx: StageContext, out: Path) -> dict:
    ft = ctx.cfg.finetune
    prepared = setup(ctx)
    # The learning curve is rank 0's: the other ranks of a torchrun job only train.
    curve = None
    if ft.curve_every > 0 and ctx.world.main:
        curve = _learning_curve(ctx, prepared.model, out)
    result = train_setup(ctx, prepared, out, on_checkpoint=curve)
    if curve is not None:
        curve(ft.optim.steps, force=True)
    views = get_benchmark(ctx.cfg.benchmark).views
    save_decoder(prepared.model, out, {"stage": "finetune", "n_keyframes": ft.n_keyframes, "chunk_len": ft.chunk_len,
                                       "use_query": ft.use_query, "views": list(views)})
    return training_metrics(prepared.sequences, prepared.model, result, ft.optim.batch_size)


def policy_maker(finetune: Artifact, device: torch.device | str = "cpu") -> Callable[..., VLAPolicy]:
    """Load a ``finetune`` artifact's decoder and the tokenizers of its own inputs once; the
    function returned builds policies over them (keyword arguments ``temperature``, ``seed``,
    ``frames`` as for `VLAPolicy`), each with its own episodes and sampling generator."""
    decoder, meta = load_decoder(finetune.path, device)
    return _policy_maker(decoder, lambda stage: finetune.input(stage).path, device, meta)


def trained_views(finetune: Artifact) -> list[str]:
    """The camera views of every keyframe the artifact's decoder was trained on, in order."""
    return list(json.loads((finetune.path / VLA_META).read_text()).get("views", ["image"]))


def load_policy(finetune: Artifact, device: torch.device | str = "cpu", temperature: float = 0.0,
                seed: int = 0, benchmark: Benchmark | None = None) -> VLAPolicy:
    """The closed-loop policy of a ``finetune`` artifact, with the tokenizers of its own inputs,
    seeing ``benchmark``'s camera views (None: the one image of the tabletop world)."""
    trained = trained_views(finetune)
    given = list(benchmark.views) if benchmark is not None else ["image"]
    if len(trained) != len(given):
        raise UserError(f"{finetune.path}: the decoder was trained on camera views {trained}; benchmark.views gives {given}")
    return policy_maker(finetune, device)(temperature=temperature, seed=seed,
                                          frames=benchmark.frames if benchmark is not None else None)


def policy_of(ctx: StageContext, model: VLADecoder, benchmark: Benchmark) -> VLAPolicy:
    """The closed-loop policy of a decoder this stage is training (greedy), with its inputs' tokenizers."""
    return _policy_maker(model, ctx.input_path, ctx.device, ctx.cfg.finetune)(frames=benchmark.frames)


def _policy_maker(decoder: VLADecoder, input_path: Callable[[str], Path], device: torch.device | str,
                  window: Mapping) -> Callable[..., VLAPolicy]:
    """Policies over ``decoder`` with the tokenizers of the ``vq``, ``fast`` and ``data`` artifacts
    ``input_path`` finds; ``window`` gives ``n_keyframes``, ``chunk_len`` and ``use_query``."""
    return partial(VLAPolicy, decoder, load_tokenizer(input_path("vq"), device),
                   FastTokenizer.load(input_path("fast") / TOKENIZER_DIR), text_ids(input_path("data")),
                   int(window["n_keyframes"]), int(window["chunk_len"]), bool(window["use_query"]))


def _learning_curve(ctx: StageContext, model: VLADecoder, out: Path) -> LearningCurve:
    cfg, ft = ctx.cfg, ctx.cfg.finetune
    benchmark = get_benchmark(cfg.benchmark)
    return LearningCurve(policy_of(ctx, model, benchmark), list(cfg.eval.suites), ft.curve_episodes_per_task,
                         cfg.benchmark.image_size, ft.curve_every, out / CURVE_FILE, ctx.tracker,
                         plain(cfg.benchmark.task_indices), benchmark=benchmark)


def _latent_dim(ctx: StageContext, latents: np.ndarray | None) -> int:
    """The latent head's size: the fine-tuning target's, else the pre-trained head's (kept as is)."""
    if latents is not None:
        return int(latents.shape[1])
    if from_pretrain(ctx.cfg):
        return int(json.loads((ctx.input_path("pretrain") / VLA_META).read_text())["latent_dim"])
    return 0
