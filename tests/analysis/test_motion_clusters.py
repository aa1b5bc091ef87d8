import numpy as np
import pandas as pd
import pytest

from cowvla._analysis.motion_clusters import (
    accumulate_deltas,
    cluster_motion,
    cluster_purity,
    confidence_band,
    motion_trajectories,
    plot_cluster_examples,
    plot_motion_clusters,
    resample,
)

DIRECTIONS = {"down": (0, 1), "up": (0, -1), "right": (1, 0), "left": (-1, 0)}


def planted_clips(sizes=(5, 6, 7, 8), dim=12, seed=0):
    """Clips whose features move along one of four planted 2-D directions, embedded in ``dim`` dims."""
    rng = np.random.default_rng(seed)
    embed = rng.normal(size=(2, dim))
    features, tasks, paths = [], [], []
    for (name, direction), size in zip(DIRECTIONS.items(), sizes):
        for _ in range(size):
            steps = rng.integers(16, 40)
            s = np.linspace(0, 1, steps)[:, None]
            # monotone move plus a bend, so trajectories are curves, not lines
            path = s * np.array(direction) * rng.uniform(0.8, 1.2) + 0.3 * np.sin(np.pi * s) * np.array(direction[::-1])
            offset = rng.normal(size=dim) * 5  # a per-clip static offset the deltas must remove
            features.append(path @ embed + offset + rng.normal(scale=1e-3, size=(steps, dim)))
            tasks.append(name)
            paths.append(path - path[0])
    return features, tasks, paths


def test_accumulated_deltas_are_displacement_from_first_frame():
    x = np.random.default_rng(1).normal(size=(7, 3))
    np.testing.assert_allclose(accumulate_deltas(x), x - x[0])


def test_resample_is_exact_on_linear_sequences_and_keeps_endpoints():
    seq = np.stack([np.arange(5.0), 10 - 2 * np.arange(5.0)], axis=1)
    out = resample(seq, 9)
    np.testing.assert_allclose(out[:, 0], np.linspace(0, 4, 9))
    np.testing.assert_allclose(out[:, 1], np.linspace(10, 2, 9))


def test_pca_recovers_planted_plane_up_to_a_linear_map():
    features, _, paths = planted_clips()
    traj, explained = motion_trajectories(features, length=24)
    assert traj.shape == (len(features), 24, 2)
    assert explained.sum() > 0.99
    planted = np.concatenate([resample(p, 24) for p in paths])
    design = np.hstack([planted, np.ones((len(planted), 1))])
    coef, *_ = np.linalg.lstsq(design, traj.reshape(-1, 2), rcond=None)
    residual = traj.reshape(-1, 2) - design @ coef
    assert residual.var() / traj.reshape(-1, 2).var() < 1e-3
    assert abs(np.linalg.det(coef[:2])) > 1e-3  # the map is invertible: nothing collapsed


def test_kmeans_recovers_planted_groups_largest_first():
    features, tasks, _ = planted_clips(sizes=(5, 6, 7, 8))
    result = cluster_motion(features, length=24, k=4, seed=0, task_labels=tasks)
    assert result.purity == 1.0
    assert np.bincount(result.labels).tolist() == [8, 7, 6, 5]
    for c in range(4):
        np.testing.assert_allclose(result.centers[c], result.trajectories[result.labels == c].mean(axis=0), atol=1e-6)


def test_cluster_purity_counts_majority_labels():
    assert cluster_purity([0, 0, 1, 1], ["a", "a", "b", "b"]) == 1.0
    assert cluster_purity([0, 0, 0, 0], ["a", "a", "a", "b"]) == 0.75


def test_confidence_band_covers_truth_and_shrinks_with_members():
    rng = np.random.default_rng(0)
    truth = np.stack([np.linspace(0, 1, 20), np.sin(np.linspace(0, 3, 20))], axis=1)

    def band(n):
        members = truth + rng.normal(scale=0.5, size=(n, 20, 2))
        return confidence_band(members)

    mean, low, high = band(100)
    assert np.all(low <= mean) and np.all(mean <= high)
    assert ((low <= truth) & (truth <= high)).mean() > 0.85  # nominal 95 %
    _, low_small, high_small = band(10)
    _, low_large, high_large = band(1000)
    width_small, width_large = np.mean(high_small - low_small), np.mean(high_large - low_large)
    assert width_large < width_small / 5  # SE ∝ 1/√n: a 100× larger cluster gives a ~10× narrower band


def test_single_member_band_collapses_onto_member():
    member = np.random.default_rng(0).normal(size=(1, 5, 2))
    mean, low, high = confidence_band(member)
    np.testing.assert_array_equal(low, member[0])
    np.testing.assert_array_equal(high, member[0])


def test_plots_write_png_and_csv(tmp_path):
    features, tasks, _ = planted_clips(sizes=(3, 3, 4, 4))
    result = cluster_motion(features, length=16, task_labels=tasks)
    files = plot_motion_clusters(result, tmp_path)
    assert files.png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = pd.read_csv(files.csv)
    means = data[data["series"] == "mean"]
    assert len(means) == 4 * 16
    assert (means["pc1_low"] <= means["pc1"] + 1e-12).all()

    rng = np.random.default_rng(0)
    clips = [rng.integers(0, 255, size=(len(f), 8, 8, 3), dtype=np.uint8) for f in features]
    examples = plot_cluster_examples(result, clips, tmp_path, n_clips=2, n_frames=3)
    assert examples.png.stat().st_size > 0
    shown = pd.read_csv(examples.csv)
    assert len(shown) == 4 * 2 * 3
    for row in shown.itertuples():
        assert result.labels[row.clip] == row.cluster
    assert shown.groupby("clip")["frame"].max().eq([len(features[c]) - 1 for c in shown.groupby("clip").size().index]).all()


def test_examples_reject_misaligned_clips(tmp_path):
    features, _, _ = planted_clips(sizes=(2, 2, 2, 2))
    result = cluster_motion(features, length=8)
    with pytest.raises(ValueError, match="clips"):
        plot_cluster_examples(result, [np.zeros((3, 4, 4, 3), np.uint8)], tmp_path)


def test_too_few_clips_or_dimensions_are_rejected():
    with pytest.raises(ValueError, match="2 clips"):
        motion_trajectories([np.zeros((4, 3))])
    with pytest.raises(ValueError, match="2 dimensions"):
        motion_trajectories([np.zeros((4, 1)), np.ones((5, 1))])
