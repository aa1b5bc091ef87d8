"""Latent-motion clusters: PCA trajectories of accumulated motion deltas, grouped by KMeans.

Reproduces the appendix figure "Visualization of latent-motion clusters and corresponding
video examples" (More Visualization, `fig:motion_tsne_libero_vis`): (a) one subplot per cluster
with its mean 2-D trajectory and 95 % confidence band, (b) two example clips × three frames per
cluster. The recipe follows the appendix text: per-frame motion features → accumulated
frame-wise differences → resampled to a fixed length → standardised globally → PCA, first two
components as a 2-D trajectory per clip → unsupervised clustering. `cluster_purity` (agreement
of clusters with task labels) goes beyond the paper, which only inspects clusters by eye, and so
do the linear probes of the end effector's displacement from z_m and z_s
(`cowvla.metrics.motion_probe`, on the same demo clips as the lme stage's metrics).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig
from sklearn.cluster import KMeans
from sklearn.decomposition import PCA

from ._figure import FigureFiles, check_frames, new_figure, save_figure, show_image
from .base import Written, at_least, write_json
from .clips import clip_steps, encode, motion_features, spread_windows
from .sources import LMEInputs, find_lme
from cowvla.data.lerobot import LeRobotDataset
from cowvla.envs.tabletop import all_tasks
from cowvla.errors import UserError
from cowvla.metrics.motion_probe import motion_probes
from cowvla.stages.lme import load_extractor
from cowvla.training.loop import pick_device


@dataclass
class MotionClusters:
    """Clip trajectories in the 2-D PCA plane and their clusters.

    Parameters:
        trajectories: ``(N, L, 2)`` per-clip trajectory over the first two principal components.
        labels: ``(N,)`` cluster index per clip; clusters are numbered by size, largest first.
        centers: ``(k, L, 2)`` KMeans centres, i.e. the mean trajectory of each cluster.
        explained_variance: ``(2,)`` explained-variance ratio of the two components.
        purity: `cluster_purity` against the task labels, ``None`` when none were given.
    """

    trajectories: np.ndarray
    labels: np.ndarray
    centers: np.ndarray
    explained_variance: np.ndarray
    purity: float | None = None

    @property
    def k(self) -> int:
        return len(self.centers)


def accumulate_deltas(features: np.ndarray) -> np.ndarray:
    """``(T, D)`` per-frame features → ``(T, D)`` running sum of ``x_t − x_{t−1}`` (0 at t=0)."""
    deltas = np.diff(features, axis=0, prepend=features[:1])
    return np.cumsum(deltas, axis=0)


def resample(sequence: np.ndarray, length: int) -> np.ndarray:
    """Linearly interpolate a ``(T, D)`` sequence onto ``length`` evenly spaced time points."""
    t_old = np.linspace(0.0, 1.0, len(sequence))
    t_new = np.linspace(0.0, 1.0, length)
    if len(sequence) == 1:  # a single frame has no time axis to interpolate along
        return np.repeat(sequence, length, axis=0)
    return np.stack([np.interp(t_new, t_old, sequence[:, d]) for d in range(sequence.shape[1])], axis=1)


def standardise(sequences: np.ndarray) -> np.ndarray:
    """Z-score ``(N, L, D)`` with one mean/std per dimension over all clips and steps."""
    mean = sequences.mean(axis=(0, 1))
    std = sequences.std(axis=(0, 1))
    return (sequences - mean) / np.where(std > 0, std, 1.0)  # constant dims carry no motion


def motion_trajectories(features: Sequence[np.ndarray], length: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Per-clip ``(T_i, D)`` features → ``(N, L, 2)`` PCA trajectories and explained-variance ratio.

    PCA is fitted on every (clip, step) point, so each clip becomes a path in one shared plane.
    """
    if len(features) < 2 or length < 2:
        raise ValueError(f"need at least 2 clips and length >= 2, got {len(features)} clips, length {length}")
    if min(np.shape(f)[1] for f in features) < 2:
        raise ValueError("features need at least 2 dimensions for a 2-D PCA trajectory")
    sequences = np.stack([resample(accumulate_deltas(np.asarray(f, dtype=np.float64)), length) for f in features])
    z = standardise(sequences)
    n, steps, dim = z.shape
    pca = PCA(n_components=2)
    projected = pca.fit_transform(z.reshape(n * steps, dim))  # (N·L, D) → (N·L, 2)
    return projected.reshape(n, steps, 2), pca.explained_variance_ratio_


def cluster_trajectories(trajectories: np.ndarray, k: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """KMeans on flattened ``(N, L, 2)`` trajectories → labels ``(N,)`` and centres ``(k, L, 2)``.

    Clusters are renumbered by size (largest first) so that figures are stable across seeds.
    """
    n, steps, _ = trajectories.shape
    kmeans = KMeans(n_clusters=k, n_init=10, random_state=seed).fit(trajectories.reshape(n, -1))
    order = np.argsort(-np.bincount(kmeans.labels_, minlength=k), kind="stable")
    rank = np.empty(k, dtype=int)
    rank[order] = np.arange(k)
    return rank[kmeans.labels_], kmeans.cluster_centers_[order].reshape(k, steps, 2)


def cluster_purity(labels: np.ndarray, task_labels: Sequence) -> float:
    """Fraction of clips whose cluster's most common task label is their own (1.0 = pure)."""
    table = pd.crosstab(np.asarray(labels), np.asarray(task_labels))
    return float(table.max(axis=1).sum() / table.to_numpy().sum())


def confidence_band(members: np.ndarray, z: float = 1.96) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean ``(L, 2)`` of ``(n, L, 2)`` member trajectories and its ``mean ± z·SE`` band per step.

    A single member has no standard error; its band collapses onto the mean.
    """
    mean = members.mean(axis=0)
    n = len(members)
    se = members.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.zeros_like(mean)
    return mean, mean - z * se, mean + z * se


def cluster_motion(
    features: Sequence[np.ndarray],
    length: int = 32,
    k: int = 4,
    seed: int = 0,
    task_labels: Sequence | None = None,
) -> MotionClusters:
    """The whole recipe: features of each clip → trajectories → clusters (→ purity)."""
    trajectories, explained = motion_trajectories(features, length)
    labels, centers = cluster_trajectories(trajectories, k, seed)
    purity = None if task_labels is None else cluster_purity(labels, task_labels)
    return MotionClusters(trajectories, labels, centers, explained, purity)


def _band_polygon(mean: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """A tube around a 2-D path: offset along the path's normal by the per-step CI ellipse radius."""
    a, b = ((high - low) / 2).T  # half-widths of the axis-aligned CI along pc1, pc2
    tangent = np.gradient(mean, axis=0)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    norm = np.linalg.norm(normal, axis=1)
    nx, ny = np.where(norm > 0, normal.T / np.where(norm > 0, norm, 1), np.array([[0.0], [1.0]]))
    # radius of the ellipse (a, b) in direction (nx, ny); a degenerate ellipse is a segment
    denom = np.hypot(b * nx, a * ny)
    radius = np.where(denom > 0, a * b / np.where(denom > 0, denom, 1), np.maximum(a, b))
    offset = np.stack([nx, ny], axis=1) * radius[:, None]
    return np.concatenate([mean + offset, (mean - offset)[::-1]])


def plot_motion_clusters(result: MotionClusters, out_dir: str | Path, stem: str = "motion_clusters") -> FigureFiles:
    """Panel (a): one subplot per cluster, members faint, mean bold, 95 % band shaded."""
    fig = new_figure(3.0 * result.k, 3.0)
    axes = fig.subplots(1, result.k, squeeze=False)[0]
    rows = []
    for c, ax in enumerate(axes):
        members = result.trajectories[result.labels == c]
        for i, traj in zip(np.flatnonzero(result.labels == c), members):
            ax.plot(traj[:, 0], traj[:, 1], color="tab:gray", alpha=0.2, lw=0.7)
            rows += [dict(cluster=c, series=f"clip_{i}", step=s, pc1=x, pc2=y) for s, (x, y) in enumerate(traj)]
        if len(members) == 0:  # KMeans can leave a cluster empty on degenerate inputs
            ax.set_title(f"Cluster {c + 1} (empty)", fontsize=9)
            continue
        mean, low, high = confidence_band(members)
        ax.fill(*_band_polygon(mean, low, high).T, color="tab:blue", alpha=0.3, lw=0)
        ax.plot(mean[:, 0], mean[:, 1], color="tab:blue", lw=2.5)
        ax.annotate("", xy=mean[-1], xytext=mean[-2], arrowprops=dict(arrowstyle="-|>", color="tab:blue", lw=2))
        ax.set_title(f"Cluster {c + 1} (n={len(members)})", fontsize=9)
        ax.set_xlabel("PC1")
        rows += [
            dict(cluster=c, series="mean", step=s, pc1=m[0], pc2=m[1], pc1_low=lo[0], pc1_high=hi[0], pc2_low=lo[1], pc2_high=hi[1])
            for s, (m, lo, hi) in enumerate(zip(mean, low, high))
        ]
    axes[0].set_ylabel("PC2")
    return save_figure(fig, pd.DataFrame(rows), out_dir, stem)


def plot_cluster_examples(
    result: MotionClusters,
    clips: Sequence[np.ndarray],
    out_dir: str | Path,
    n_clips: int = 2,
    n_frames: int = 3,
    seed: int = 0,
    stem: str = "motion_cluster_examples",
) -> FigureFiles:
    """Panel (b): per cluster, ``n_clips`` random member clips × ``n_frames`` uniformly spaced frames.

    ``clips[i]`` is the ``(T, H, W, 3)`` uint8 video of clip ``i``, in the order of the features.
    """
    if len(clips) != len(result.labels):
        raise ValueError(f"got {len(clips)} clips for {len(result.labels)} clustered trajectories")
    rng = np.random.default_rng(seed)
    fig = new_figure(1.4 * n_clips * n_frames, 1.5 * result.k)
    axes = fig.subplots(result.k, n_clips * n_frames, squeeze=False)
    rows = []
    for c in range(result.k):
        members = np.flatnonzero(result.labels == c)
        chosen = rng.choice(members, size=min(n_clips, len(members)), replace=False)
        for ax in axes[c]:
            ax.axis("off")  # a cluster with fewer members than n_clips leaves blank cells
        for j, i in enumerate(chosen):
            clip = check_frames(clips[i], f"clips[{i}]")
            for f, t in enumerate(np.linspace(0, len(clip) - 1, n_frames).round().astype(int)):
                show_image(axes[c, j * n_frames + f], clip[t], f"C{c + 1} clip {i} t={t}")
                rows.append(dict(cluster=c, clip=int(i), frame=int(t)))
    return save_figure(fig, pd.DataFrame(rows), out_dir, stem)


# --- cowvla analyze ----------------------------------------------------------------------

DESCRIPTION = 'latent-motion PCA trajectories clustered by KMeans, with example clips (appendix)'


find = find_lme


def run(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Encode ~``analysis.n_clips`` clips of the video split and cluster their motion trajectories."""
    a = cfg.analysis
    at_least("analysis.k", a.k, 1)
    at_least("analysis.length", a.length, 2)
    at_least("analysis.n_clips", a.n_clips, max(2, a.k))
    device = pick_device(cfg.device)
    extractor = load_extractor(inputs.lme.path, device)
    steps = clip_steps(extractor, inputs.lme)
    video = LeRobotDataset(inputs.data.path / "video")
    windows = spread_windows(video.episode_lengths, int(steps[-1]) + 1, a.n_clips)
    if len(windows) < max(2, a.k):
        raise UserError(f"{inputs.data.path / 'video'}: only {len(windows)} clips of {steps[-1] + 1} frames; "
                        f"need at least {max(2, a.k)} for analysis.k={a.k}")
    clips = np.stack([video.frames(e, t + steps) for e, t in windows])  # (M, f, H, W, 3)
    features = np.concatenate([motion_features(enc) for enc in encode(extractor, clips, device)])  # (M, f, D)
    tasks = all_tasks()
    labels = [tasks[i].name for i in video.task_indices[windows[:, 0]]]
    result = cluster_motion(list(features), length=a.length, k=a.k, seed=a.seed, task_labels=labels)
    panel_a = plot_motion_clusters(result, out)
    panel_b = plot_cluster_examples(result, list(clips), out, seed=a.seed)
    metrics = {"purity": result.purity, "explained_variance_pc1": float(result.explained_variance[0]),
               "explained_variance_pc2": float(result.explained_variance[1]), "n_clips": len(clips), "k": a.k}
    lme_config = inputs.lme.manifest["config"]
    # The extractor's own probe settings; an artifact from before the probes takes today's config.
    probe_clips = lme_config["lme"].get("probe_clips", cfg.lme.probe_clips)
    if probe_clips > 0:
        metrics.update(motion_probes(extractor, LeRobotDataset(inputs.data.path / "demos"), steps, probe_clips,
                                     lme_config.get("seed", a.seed), device))
    summary = write_json(out / "motion_clusters.json", {
        **metrics, "tasks": len(set(labels)), "cluster_sizes": np.bincount(result.labels, minlength=a.k).tolist(),
        "feature_dim": int(features.shape[-1]), "lme": str(inputs.lme.path),
    })
    return Written([panel_a.png, panel_a.csv, panel_b.png, panel_b.csv, summary], metrics)
