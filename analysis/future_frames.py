"""Future-frame predictions of different pre-training strategies, side by side with the truth.

Reproduces Fig. 5 (`fig:univla_cotvla_ours`, appendix `fig:univla_cotvla_ours_supp`): per task,
the terminal frame predicted by each method (world model, single goal frame, ours) next to the
true one. The paper's failure mode "results with no changes" is measured, not just shown: the CSV
holds each prediction's PSNR against the true terminal frame and, when the initial frame is
given, how much of the true change from the initial frame the prediction reproduces.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig

from ._figure import FigureFiles, check_frames, new_figure, psnr, save_figure, show_image
from .base import Found, Written, at_least
from .clips import evenly
from .sources import finished_runs, latest_run_artifact, ablation_figures
from cowvla.artifacts import Artifact
from cowvla.data.frames import to_uint8
from cowvla.data.lerobot import LeRobotDataset
from cowvla.envs.tabletop import all_tasks
from cowvla.errors import UserError
from cowvla.models.vla.generation import generate_visual_tokens
from cowvla.models.vla.sequences import build_multiframe_pretrain, build_pretrain
from cowvla.stages.pipeline import runs_root
from cowvla.stages.vla_common import load_decoder, text_ids
from cowvla.stages.vq import load_tokenizer, load_tokens
from cowvla.tokenizers.text import TextIds
from cowvla.training.loop import pick_device


def change_ratio(initial: np.ndarray, predicted: np.ndarray, truth: np.ndarray) -> float:
    """Mean |predicted − initial| over mean |truth − initial|: 0 for a frame that did not change."""
    moved = np.abs(truth.astype(np.float32) - initial.astype(np.float32)).mean()
    if moved == 0:
        raise ValueError("the true terminal frame equals the initial frame; the ratio is undefined")
    return float(np.abs(predicted.astype(np.float32) - initial.astype(np.float32)).mean() / moved)


def plot_future_frames(
    predictions: Mapping[str, np.ndarray],
    truth: np.ndarray,
    out_dir: str | Path,
    initial: np.ndarray | None = None,
    tasks: Sequence[str] | None = None,
    stem: str = "future_frames",
) -> FigureFiles:
    """Rows = tasks; columns = (Initial), each method in ``predictions`` order, Ground truth.

    ``truth``, ``initial`` and every prediction are ``(n_tasks, H, W, 3)`` uint8 (or one
    ``(H, W, 3)`` frame for a single task).
    """
    truth = check_frames(truth, "truth")
    truth = truth[None] if truth.ndim == 3 else truth
    preds = {name: check_frames(p, name) for name, p in predictions.items()}
    preds = {name: p[None] if p.ndim == 3 else p for name, p in preds.items()}
    for name, p in preds.items():
        if p.shape != truth.shape:
            raise ValueError(f"prediction {name!r} has shape {p.shape}, truth has {truth.shape}")
    if initial is not None:
        initial = check_frames(initial, "initial")
        initial = initial[None] if initial.ndim == 3 else initial
    tasks = list(tasks) if tasks is not None else [f"task {i + 1}" for i in range(len(truth))]
    if len(tasks) != len(truth):
        raise ValueError(f"got {len(tasks)} task names for {len(truth)} tasks")
    columns = (["Initial"] if initial is not None else []) + list(preds) + ["Ground truth"]
    fig = new_figure(1.8 * len(columns), 1.9 * len(truth))
    axes = fig.subplots(len(truth), len(columns), squeeze=False)
    rows = []
    for r, task in enumerate(tasks):
        images = ([initial[r]] if initial is not None else []) + [p[r] for p in preds.values()] + [truth[r]]
        for c, (name, image) in enumerate(zip(columns, images)):
            show_image(axes[r, c], image, name if r == 0 else None)
        axes[r, 0].set_ylabel(task, fontsize=8)
        for name, p in preds.items():
            row = dict(task=task, method=name, psnr_db=psnr(p[r], truth[r]))
            if initial is not None:
                row["change_ratio"] = change_ratio(initial[r], p[r], truth[r])
            rows.append(row)
    return save_figure(fig, pd.DataFrame(rows), out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'future frames predicted by the pre-trained decoders vs the truth (Fig. 5)'


def default_ablations() -> list[str]:
    """The variants whose ablation file sets ``figures.future_frames`` (the figure's rows)."""
    return [name for name, figures in ablation_figures().items() if figures.future_frames]


@dataclass
class Chain:
    """One pre-trained decoder and what it was trained from; it predicts ``horizon`` steps on."""

    ablation: str
    pretrain: Artifact
    vq: Artifact
    data: Artifact
    horizon: int
    query: bool  # the prompt carries Q ([T, v1, Q, boi]) rather than [T, v1, boi]


def find(cfg: DictConfig, overrides: list[str]) -> Found:
    ablations = list(cfg.analysis.ablations or default_ablations())
    runs = finished_runs(cfg, "pretrain")
    chains, notes = [], []
    for name in ablations:
        found = latest_run_artifact(cfg, runs, "pretrain", name)
        if found is None:
            notes.append(f"{name}: no finished pretrain run (with its artifact); skipped")
            continue
        pre = found[1].manifest["config"]["pretrain"]
        if pre["layout"] == "latent" and pre["use_vf"]:
            horizon, query = pre["clip_len"] - 1, pre["target"] != "none"
        elif pre["layout"] == "multiframe":
            horizon, query = pre["frame_gap"], False
        else:
            notes.append(f"{name}: pre-trained without a future frame (layout {pre['layout']}, "
                         f"use_vf {pre['use_vf']}); skipped")
            continue
        chains.append(Chain(name, found[1], found[1].input("vq"), found[1].input("data"), horizon, query))
    if not chains:
        raise UserError(f"no pretrain run of {', '.join(ablations)} that predicts frames under {runs_root(cfg)}; "
                        "run `cowvla train +ablation=motion_cot` first")
    same = [c for c in chains if c.data.key == chains[0].data.key]
    notes += [f"{c.ablation}: trained on another dataset ({c.data.path}); skipped" for c in chains if c not in same]
    return Found(same, {c.ablation: str(c.pretrain.path) for c in same}, notes)


def future_prompt(text_ids: list[int], v1: np.ndarray, layout, query: bool) -> list[int]:
    """The pre-training sequence up to its future frame: ``bos T boi v1 eoi [Q] boi``."""
    if query:
        seq = build_pretrain(text_ids, v1, None, layout, use_query=True)  # bos T boi v1 eoi Q eos
    else:
        seq = build_multiframe_pretrain(text_ids, [v1], layout)  # bos T boi v1 eoi eos
    ids = seq.input_ids.tolist()
    assert ids[-1] == layout.eos_id
    return ids[:-1] + [layout.boi_id]


@torch.no_grad()
def _predict(chain: Chain, demos: LeRobotDataset, episodes: np.ndarray, text: TextIds, device) -> np.ndarray:
    model, _ = load_decoder(chain.pretrain.path, device)
    vq = load_tokenizer(chain.vq.path, device)
    tokens = load_tokens(chain.vq.path, "demos")
    first = np.concatenate([[0], np.cumsum(demos.episode_lengths)])[episodes]  # flat index of each frame 0
    prompts = [future_prompt(text(demos.instructions[e]), tokens[i], model.layout, chain.query)
               for e, i in zip(episodes, first)]
    generated = generate_visual_tokens(model, prompts, vq.tokens_per_image)
    return to_uint8(vq.decode_ids(torch.as_tensor(generated.local_ids, device=device)))


def _short(label: str, n: int = 28) -> str:
    """A figure row label that fits beside a row of images."""
    return label if len(label) <= n else label[: n - 1] + "…"


def run(cfg: DictConfig, chains: list[Chain], out: Path) -> Written:
    """Per demo (frame 0 as v1), each chain's predicted future frame beside the true one.

    Chains whose future lies a different number of steps ahead (UniVLA's frames are frame_gap
    apart, CoT-VLA's and ours f − 1) are compared with their own truth, one figure per horizon.
    """
    at_least("analysis.n_examples", cfg.analysis.n_examples, 1)
    device = pick_device(cfg.device)
    data = chains[0].data
    demos = LeRobotDataset(data.path / "demos")
    episodes = evenly(demos.num_episodes, cfg.analysis.n_examples)
    text = text_ids(data.path)
    tasks = all_tasks()
    names = [_short(f"{tasks[i].suite}/{tasks[i].name}") for i in demos.task_indices[episodes]]
    initial = np.stack([demos.frames(e, [0])[0] for e in episodes])
    files, metrics = [], {}
    horizons = sorted({c.horizon for c in chains})
    for h in horizons:
        group = [c for c in chains if c.horizon == h]
        truth = np.stack([demos.frames(e, [min(h, demos.episode_lengths[e] - 1)])[0] for e in episodes])
        predictions = {c.ablation: _predict(c, demos, episodes, text, device) for c in group}
        stem = "future_frames" if len(horizons) == 1 else f"future_frames_h{h}"
        figure = plot_future_frames(predictions, truth, out, initial=initial, tasks=names, stem=stem)
        files += [figure.png, figure.csv]
        for method, part in pd.read_csv(figure.csv).groupby("method"):
            metrics[f"psnr_db/{method}"] = float(part["psnr_db"].mean())
            metrics[f"change_ratio/{method}"] = float(part["change_ratio"].mean())
            metrics[f"horizon/{method}"] = h
    return Written(files, metrics)
