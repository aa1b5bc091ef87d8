"""Linear probes of a fine-tuned policy: what can be read from its state where it decides?

At the decision point (the last prompt token, whose logits give the first action token) a
policy has to know where the end effector is, where the object to pick lies and where it is
going. Ridge regressions from that hidden state to each of these, fitted on expert-driven
states of fresh episodes and scored on held-out episodes, say how much of it is linearly there.
The one-hot VQ codes of the same frame are probed beside it as a reference: what the decoder
was given. Beyond the paper; it locates a closed-loop failure in perception or in acting.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig
from sklearn.linear_model import RidgeCV

from ._figure import FigureFiles, new_figure, save_figure
from .base import Found, Written, at_least, write_json
from .sources import artifacts
from cowvla.artifacts import Artifact
from cowvla.data.frames import to_tensor
from cowvla.envs.tabletop import ScriptedExpert, TabletopVecEnv, TaskSpec, eval_seeds, suite_tasks
from cowvla.envs.tabletop.world import goal_centers
from cowvla.errors import UserError
from cowvla.models.vla.generation import last_hidden_states
from cowvla.models.vla.sequences import build_action_prompt
from cowvla.policy.vla_policy import VLAPolicy
from cowvla.stages.base import plain
from cowvla.stages.finetune import load_policy
from cowvla.stages.pipeline import store_for
from cowvla.training.loop import pick_device


# Probe target -> the columns of `ProbeStates.targets` it covers.
TARGETS = {"end effector": [0, 1], "object to pick": [2, 3], "place region": [4, 5], "expert action": [6, 7]}
ALPHAS = np.logspace(-2, 3, 12)


@dataclass
class ProbeStates:
    """Probe inputs and targets of ``N`` states.

    Parameters:
        features: name -> ``(N, D)`` features (the decision-point hidden state, one-hot VQ codes).
        targets: ``(N, 8)`` end effector, object to pick, where the first predicate places it
            (`goal_centers`; table units) and the expert's next motion (action units), each ``(x, y)``.
        episode: ``(N,)`` episode id, so train and test never share an episode.
    """

    features: dict[str, np.ndarray]
    targets: np.ndarray
    episode: np.ndarray


@torch.no_grad()
def decision_states(policy: VLAPolicy, codes: np.ndarray, text_ids: list[list[int]], frames: np.ndarray) -> np.ndarray:
    """``(B, H)`` final hidden state at the last token of each first-chunk prompt ``[T, v1, (Q)]``
    built from the frames' VQ ``codes`` ``(B, tokens_per_image)``; the uint8 ``frames``
    ``(B, H, W, 3)`` feed the decoder's visual stem when it has one, as in a rollout."""
    layout = policy.decoder.layout
    prompts = [build_action_prompt(t, [v], [], layout, use_query=policy.use_query).input_ids.tolist()
               for t, v in zip(text_ids, codes)]
    images = None if policy.decoder.visual_stem is None else to_tensor(frames)[:, None].to(policy.device)
    return last_hidden_states(policy.decoder, prompts, images=images).float().cpu().numpy()


def one_hot(codes: np.ndarray, codebook_size: int) -> np.ndarray:
    """``(B, tokens_per_image · codebook_size)`` one-hot encoding of VQ ``codes``."""
    out = np.zeros((len(codes), codes.shape[1] * codebook_size), dtype=np.float32)
    out[np.arange(len(codes))[:, None], np.arange(codes.shape[1])[None] * codebook_size + codes] = 1.0
    return out


def collect_states(policy: VLAPolicy, tasks: list[TaskSpec], episodes_per_task: int, image_size: int,
                   every: int = 5, max_steps: int = 40, seed: int = 0, clutter: float = 1.0) -> ProbeStates:
    """States every ``every`` steps of noise-free expert episodes of ``tasks`` from the evaluation
    seeds, on a table with the policy's benchmark ``clutter``."""
    features: dict[str, list[np.ndarray]] = {"decision state": [], "VQ one-hot": []}
    targets, episodes = [], []
    offset = 0
    for suite in dict.fromkeys(t.suite for t in tasks):
        in_suite = [t for t in tasks if t.suite == suite]
        runs = [t for t in in_suite for _ in range(episodes_per_task)]
        seeds = [s for t in in_suite for s in eval_seeds(suite, t.index, episodes_per_task)]
        env, expert = TabletopVecEnv(runs, image_size, clutter), ScriptedExpert(seed, noise=0.0)
        obs = env.reset(seeds)
        text = [policy.text(t.instruction) for t in runs]
        rows = np.arange(len(runs))
        for step in range(max_steps):
            label, executed = expert.act(env)
            alive = ~env.done
            if step % every == 0 and alive.any():
                st, goals = env.state, env.goals
                codes = policy.keyframe_ids(obs.image)
                features["decision state"].append(decision_states(policy, codes, text, obs.image)[alive])
                features["VQ one-hot"].append(one_hot(codes, policy.visual.config.codebook_size)[alive])
                y = np.concatenate([st.ee, st.obj_pos[rows, goals.obj[:, 0]], goal_centers(st, goals)[:, 0], label[:, :2]], axis=1)
                targets.append(y[alive])
                episodes.append(offset + rows[alive])
            if env.done.all():
                break
            obs, _, _ = env.step(executed)
        offset += len(runs)
    if not targets:
        raise ValueError("no state was collected; expected at least one episode")
    return ProbeStates({k: np.concatenate(v) for k, v in features.items()}, np.concatenate(targets).astype(np.float64),
                       np.concatenate(episodes))


def fit_probes(states: ProbeStates, test_every: int = 3) -> pd.DataFrame:
    """One row per (features, target): held-out R², mean error, and the predict-the-mean error.

    Every ``test_every``-th episode is held out.
    """
    test = states.episode % test_every == 0
    if test.all() or not test.any():
        raise ValueError(f"{len(np.unique(states.episode))} episodes cannot be split 1 in {test_every} into train and test")
    rows = []
    for name, x in states.features.items():
        for target, cols in TARGETS.items():
            y = states.targets[:, cols]
            probe = RidgeCV(alphas=ALPHAS).fit(x[~test], y[~test])
            error = np.linalg.norm(probe.predict(x[test]) - y[test], axis=1).mean()
            mean_error = np.linalg.norm(y[~test].mean(0) - y[test], axis=1).mean()
            rows.append(dict(features=name, target=target, r2=float(probe.score(x[test], y[test])),
                             error=float(error), mean_error=float(mean_error), n_train=int((~test).sum()),
                             n_test=int(test.sum())))
    return pd.DataFrame(rows)


def plot_probes(table: pd.DataFrame, out_dir, stem: str = "policy_probes") -> FigureFiles:
    """Held-out R² per target, one bar per feature set; the CSV is ``table``."""
    names, targets = list(dict.fromkeys(table["features"])), list(TARGETS)
    fig = new_figure(1.6 * len(targets) + 1.5, 3.2)
    ax = fig.subplots()
    width = 0.8 / len(names)
    for i, name in enumerate(names):
        r2 = table[table["features"] == name].set_index("target").loc[targets, "r2"]
        ax.bar(np.arange(len(targets)) + (i - (len(names) - 1) / 2) * width, r2.clip(lower=-0.2), width, label=name)
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(np.arange(len(targets)), targets, fontsize=8)
    ax.set_ylabel("held-out R² (clipped at -0.2)")
    ax.set_ylim(-0.2, 1.0)
    ax.legend(fontsize=7)
    ax.set_title(f"linear probes, {int(table['n_test'].iloc[0])} held-out states", fontsize=9)
    return save_figure(fig, table, out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = "linear probes of a fine-tuned policy's decision state: end effector, object, goal, action"


def find(cfg: DictConfig, overrides: list[str]) -> Found:
    if cfg.analysis.checkpoint is not None:
        finetune = Artifact.at(cfg.analysis.checkpoint, "finetune", "analysis.checkpoint")
    else:
        every = artifacts(store_for(cfg), "finetune")
        if not every:
            raise UserError(f"no finetune artifact under {store_for(cfg).root}; run `cowvla train +ablation=motion_cot` "
                            "first or pass analysis.checkpoint=DIR")
        finetune = every[-1]
    return Found(finetune, {"finetune": str(finetune.path)})


def run(cfg: DictConfig, finetune: Artifact, out: Path) -> Written:
    """Ridge probes from the policy's decision-point state (and from the frame's VQ codes) to the
    end effector, the object to pick, the place region and the expert's action."""
    at_least("analysis.probe_episodes", cfg.analysis.probe_episodes, 1)
    if cfg.benchmark.kind != "tabletop":
        raise UserError(f"benchmark.kind={cfg.benchmark.kind}: policy-probes reads the tabletop world's privileged "
                        "state (end effector, objects, goals); expected benchmark=tabletop_cpu or tabletop")
    policy = load_policy(finetune, pick_device(cfg.device))
    tasks = suite_tasks(list(cfg.eval.suites), plain(cfg.benchmark.task_indices))
    # The frames must be the size the policy's tokenizer was trained on, whatever the preset now.
    states = collect_states(policy, tasks, cfg.analysis.probe_episodes, policy.visual.config.image_size,
                            seed=cfg.analysis.seed, clutter=cfg.benchmark.clutter)
    table = fit_probes(states)
    figure = plot_probes(table, out)
    metrics = {f"r2/{r.features}/{r.target}".replace(" ", "_"): r.r2 for r in table.itertuples()}
    summary = write_json(out / "policy_probes.json", {"r2": metrics, "n_states": len(states.targets),
                                                       "finetune": str(finetune.path)})
    return Written([figure.png, figure.csv, summary], metrics)
