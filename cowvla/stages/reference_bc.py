"""Stages ``state_bc`` and ``pixel_bc``: the reference policies of the learnability ladder.

Each trains a behaviour-cloning policy on the action-labelled ``demos`` split (the decoder's
fine-tuning data) to predict the ``finetune.chunk_len``-step chunk that starts at every demo
step, with an L1 loss; the chunk is executed open loop at evaluation, as the decoder's is.
``state_bc`` reads the privileged state the demos recorded (``observation.environment_state``),
``pixel_bc`` the frames; both read the instruction. Their artifacts depend only on the data
and their own config, so every variant of a sweep shares them.

    cowvla eval policy=state_bc      # trains the reference policy first if it is missing
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig

from cowvla.artifacts import Artifact
from cowvla.benchmarks import get_benchmark
from cowvla.data.frames import SplitFrames, to_tensor
from cowvla.data.lerobot import ENV_STATE_KEY, LeRobotDataset
from cowvla.errors import UserError
from cowvla.models.reference import PixelBC, PixelBCConfig, StateBC, StateBCConfig
from cowvla.models.reference.instruction import pad_text
from cowvla.policy.reference import PixelBCPolicy, StateBCPolicy
from cowvla.stages.base import MODEL_DIR, MODEL_FILES, StageContext, plain
from cowvla.stages.fast import chunks_at_every_step
from cowvla.stages.vla_common import text_ids
from cowvla.tokenizers.text import TextIds
from cowvla.training.loop import train

VERSION = 1  # of what this stage computes: bump it when that changes (it enters the artifact key)


def inputs(cfg: DictConfig) -> list[str]:
    return ["data"]


def config_slice(kind: str):
    def slice_(cfg: DictConfig) -> dict:
        return {kind: plain(cfg.reference[kind]), "chunk_len": cfg.finetune.chunk_len,
                "image_size": cfg.benchmark.image_size, "seed": cfg.seed, "files": MODEL_FILES}

    return slice_


class _ChunkBC(torch.nn.Module):
    """A reference policy in the training loop's contract: L1 between predicted and demo chunks."""

    def __init__(self, model: torch.nn.Module, augment: bool):
        super().__init__()
        self.model, self.augment = model, augment

    def training_losses(self, batch, step):
        inputs = batch["inputs"]
        if self.augment:
            inputs = self.model.augment(inputs)
        loss = (self.model(inputs, batch["text_ids"]) - batch["target"]).abs().mean()
        return loss, {"loss/l1": loss.item()}


def _demo_table(ctx: StageContext):
    """The demos, the instruction ids, each frame's instruction ``(N, L)`` and its chunk target ``(N, l_a, A)``."""
    demos = LeRobotDataset(ctx.input_path("data") / "demos")
    text = text_ids(ctx.input_path("data"))
    per_episode = [text(instruction) for instruction in demos.instructions]
    frame_episode = np.repeat(np.arange(demos.num_episodes), demos.episode_lengths)
    frame_text = pad_text(per_episode)[torch.from_numpy(frame_episode)]
    targets = torch.from_numpy(chunks_at_every_step(demos, ctx.cfg.finetune.chunk_len))
    return demos, text, frame_text, targets


def _fit(ctx: StageContext, out: Path, model: torch.nn.Module, inputs, text_ids, targets, optim, augment: bool,
         desc: str) -> dict:
    def make_batch(draw):
        idx = torch.as_tensor(draw.indices, dtype=torch.long)
        x = inputs(idx)
        return {"inputs": x, "text_ids": text_ids[idx], "target": targets[idx]}

    result = train(_ChunkBC(model, augment), make_batch, len(targets), optim, out, ctx.tracker, seed=ctx.cfg.seed,
                   perf=ctx.cfg.perf, device=ctx.device, desc=desc)
    model.save_pretrained(out / MODEL_DIR)
    return {"samples": len(targets), "steps": result.steps, "samples_seen": result.steps * optim.batch_size,
            "train_seconds": result.total_seconds,
            "samples_per_s": result.samples_per_s, "parameters": sum(p.numel() for p in model.parameters()),
            **{f"final/{k}": v for k, v in result.final_metrics.items()}}


def build_state_bc(ctx: StageContext, out: Path) -> dict:
    demos, text, text_ids, targets = _demo_table(ctx)
    if ENV_STATE_KEY not in demos.features:
        raise UserError(f"{demos.root}: no '{ENV_STATE_KEY}' feature; state_bc needs demos that recorded the "
                        "privileged state (regenerate the data with `cowvla data generate`)")
    states = torch.from_numpy(np.concatenate([demos.environment_state(e) for e in range(demos.num_episodes)]))
    cfg = ctx.cfg.reference.state_bc
    benchmark = get_benchmark(ctx.cfg.benchmark)
    if cfg.encoder == "entities" and not benchmark.state_segments:
        raise UserError(f"reference.state_bc.encoder=entities: benchmark {benchmark.name!r} gives no layout of its "
                        "privileged state; use reference.state_bc.encoder=mlp")
    model = StateBC(StateBCConfig(chunk_len=ctx.cfg.finetune.chunk_len, action_dim=benchmark.action_dim,
                                  text_vocab=text.tokenizer.vocab_size, state_dim=states.shape[1],
                                  segments=[[slots, width] for _, slots, width in benchmark.state_segments],
                                  **{k: v for k, v in plain(cfg).items() if k != "optim"}))
    return _fit(ctx, out, model, lambda idx: states[idx], text_ids, targets, cfg.optim, augment=False, desc="state_bc")


def build_pixel_bc(ctx: StageContext, out: Path) -> dict:
    demos, text, text_ids, targets = _demo_table(ctx)
    frames = torch.from_numpy(SplitFrames(demos).frames)  # (N, H, W, 3) uint8
    cfg = ctx.cfg.reference.pixel_bc
    model = PixelBC(PixelBCConfig(chunk_len=ctx.cfg.finetune.chunk_len, action_dim=get_benchmark(ctx.cfg.benchmark).action_dim,
                                  text_vocab=text.tokenizer.vocab_size, image_size=ctx.cfg.benchmark.image_size,
                                  **{k: v for k, v in plain(cfg).items() if k != "optim"}))
    return _fit(ctx, out, model, lambda idx: to_tensor(frames[idx].numpy()), text_ids, targets, cfg.optim,
                augment=True, desc="pixel_bc")


REFERENCE_POLICIES = {"state_bc": (StateBC, StateBCPolicy), "pixel_bc": (PixelBC, PixelBCPolicy)}


def reference_policy_maker(artifact: Artifact, text: TextIds, device: torch.device | str = "cpu"):
    """Load a ``state_bc`` / ``pixel_bc`` artifact's model once; the function returned builds its
    evaluator policies over it (``text``: the instruction ids of its data), each with its own episodes."""
    model_class, policy_class = REFERENCE_POLICIES[artifact.stage]
    return partial(policy_class, model_class.from_pretrained(artifact.path / MODEL_DIR, device), text)


def load_reference_policy(ctx: StageContext, kind: str):
    """The evaluator's policy for the run's ``state_bc`` / ``pixel_bc`` artifact."""
    return reference_policy_maker(ctx.inputs[kind], text_ids(ctx.input_path("data")), ctx.device)()
