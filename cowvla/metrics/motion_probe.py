"""Does the latent motion carry the arm's trajectory? Linear probes from an extractor's latents.

A ridge regression from the flattened z_m of a clip to the end effector's displacement over the
clip (last frame minus first, in pixels), fitted on some demos and scored (R²) on others, says
how much of the arm's motion is linearly in z_m. The same probe from z_s should score low: the
structure latent holds the scene, not what moves in it. Not zero, though: an expert's next moves
follow from the scene it starts in (where the arm and the named object are), so a z_s that holds
the scene predicts some of the displacement. ``probe_zs_still_r2`` measures that floor: the probe
from z_s of the clip's first frame held still, which cannot see the motion. A z_s that carries the
motion itself scores above it. The ``*_residual_r2`` probes take the scene out: they score each
latent on the part of the displacement that z_s of the still first frame does not predict, so a
z_s that holds only the scene scores about 0 there, whatever the scene says about the expert's
next moves, and z_m scores what it carries beyond the scene. The clips come from the ``demos``
split, which the extractor never trains on (it trains on ``video``), one clip per demo, so the
train and test clips never share an episode.
"""

from __future__ import annotations

import numpy as np
import torch
from sklearn.linear_model import RidgeCV
from sklearn.metrics import r2_score
from sklearn.model_selection import KFold, cross_val_predict
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from cowvla.data.frames import to_tensor
from cowvla.data.lerobot import LeRobotDataset

ALPHAS = np.logspace(-1, 5, 13)  # standardised features: from almost no shrinkage to almost none left
ENCODE_BATCH = 16
MIN_CLIPS = 8  # fewer leave too few rows to fit and score a probe
RESIDUAL_FOLDS = 4


def _ridge_probe():
    """Standardised features into a ridge regression whose penalty leave-one-out picks."""
    return make_pipeline(StandardScaler(), RidgeCV(alphas=ALPHAS))


def probe_r2(features: np.ndarray, targets: np.ndarray, test_fraction: float = 0.25, seed: int = 0) -> float:
    """Held-out R² (averaged over target columns) of a ridge probe ``features (N, D) → targets (N, K)``.

    One row per episode, so a random split of rows is a split of episodes. The ridge penalty is
    chosen by leave-one-out on the training rows (RidgeCV); features are standardised on them.
    """
    n = len(features)
    if n != len(targets) or n < MIN_CLIPS:
        raise ValueError(f"need at least {MIN_CLIPS} rows and as many targets, got {n} features and {len(targets)} targets")
    order = np.random.default_rng(seed).permutation(n)
    n_test = max(2, int(round(n * test_fraction)))
    test, train = order[:n_test], order[n_test:]
    probe = _ridge_probe().fit(features[train], targets[train])
    return float(r2_score(targets[test], probe.predict(features[test])))


def unpredicted_part(conditions: np.ndarray, targets: np.ndarray, seed: int = 0) -> np.ndarray:
    """``targets (N, K)`` less their out-of-fold ridge prediction from ``conditions (N, D)``: what
    of each row's target ``conditions`` cannot linearly predict. Out of fold, so a row's own target
    never shapes its prediction."""
    folds = KFold(RESIDUAL_FOLDS, shuffle=True, random_state=seed)
    return targets - cross_val_predict(_ridge_probe(), conditions, targets, cv=folds)


def demo_clip_starts(demos: LeRobotDataset, span: int, n: int, seed: int = 0) -> np.ndarray:
    """``(M, 2)`` (episode, start) of one random ``span``-frame window in each of up to ``n`` demos
    spread evenly over the split (M ≤ n); demos shorter than a window are left out."""
    rng = np.random.default_rng(seed)
    long_enough = np.flatnonzero(demos.episode_lengths >= span)
    chosen = long_enough[np.unique(np.linspace(0, len(long_enough) - 1, min(n, len(long_enough))).round().astype(int))]
    return np.array([(e, rng.integers(0, demos.episode_lengths[e] - span + 1)) for e in chosen], dtype=np.int64)


@torch.no_grad()
def motion_probes(extractor, demos: LeRobotDataset, steps: np.ndarray, n_clips: int = 512, seed: int = 0,
                  device: torch.device | str = "cpu") -> dict[str, float]:
    """``probe_zm_r2``, ``probe_zs_r2`` and ``probe_zs_still_r2``: held-out R² of the end-effector
    displacement over a clip from the posterior means of its z_m, of its z_s, and of the z_s of
    its first frame held still; ``probe_zm_residual_r2`` and ``probe_zs_residual_r2``: the same
    from z_m and z_s for the part of the displacement that the still first frame's z_s does not
    predict (all NaN with fewer than 8 demos long enough for a clip). ``steps`` are the clip's
    frame offsets."""
    windows = demo_clip_starts(demos, int(steps[-1]) + 1, n_clips, seed)
    if len(windows) < MIN_CLIPS:
        names = ["probe_zm_r2", "probe_zs_r2", "probe_zs_still_r2", "probe_zm_residual_r2", "probe_zs_residual_r2"]
        return {**dict.fromkeys(names, float("nan")), "probe_clips": float(len(windows))}
    z_m, z_s, z_s_still, shift = [], [], [], []
    for i in range(0, len(windows), ENCODE_BATCH):
        batch = windows[i : i + ENCODE_BATCH]
        frames = np.stack([demos.frames(int(e), t + steps) for e, t in batch])  # (B, f, H, W, 3)
        clips = to_tensor(frames).movedim(1, 2).to(device)
        enc = extractor.encode(clips)
        still = extractor.encode(clips, still_structure=True)
        z_m.append(extractor.z_m(enc).cpu().numpy())
        z_s.append(enc.z_s.flatten(1).cpu().numpy())
        z_s_still.append(still.z_s.flatten(1).cpu().numpy())
        shift += [demos.state(int(e))[t + steps[-1]] - demos.state(int(e))[t] for e, t in batch]
    shift = np.asarray(shift, dtype=np.float64)
    z_m, z_s, z_s_still = np.concatenate(z_m), np.concatenate(z_s), np.concatenate(z_s_still)
    beyond_scene = unpredicted_part(z_s_still, shift, seed=seed)
    return {"probe_zm_r2": probe_r2(z_m, shift, seed=seed),
            "probe_zs_r2": probe_r2(z_s, shift, seed=seed),
            "probe_zs_still_r2": probe_r2(z_s_still, shift, seed=seed),
            "probe_zm_residual_r2": probe_r2(z_m, beyond_scene, seed=seed),
            "probe_zs_residual_r2": probe_r2(z_s, beyond_scene, seed=seed),
            "probe_clips": float(len(windows))}
