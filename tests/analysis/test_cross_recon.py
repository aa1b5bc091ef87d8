import numpy as np
import pandas as pd
import pytest

from cowvla._analysis.cross_recon import (
    analyze_cross_recon,
    dilate,
    estimate_trajectory,
    heatmap_overlay,
    mask_fraction,
    plot_cross_recon,
    sample_indices,
    shuffled_mask_baseline,
    sign_test,
    trajectory_error,
)


def moving_blob_clips(steps=12, size=64, seed=0):
    """A textured static scene, and the same scene with a Gaussian blob sliding diagonally.

    The blob stands in for the arm the motion latent moves; a ±2 grey-level residue everywhere
    stands in for a decoder's imperfect reconstruction of the static part.
    """
    rng = np.random.default_rng(seed)
    background = rng.integers(40, 120, size=(size, size, 3)).astype(np.float32)
    truth = size * np.stack([np.linspace(0.19, 0.79, steps), np.linspace(0.23, 0.69, steps)], axis=1)  # (x, y)
    ys, xs = np.mgrid[0:size, 0:size]
    structure, cross = [], []
    for x, y in truth:
        blob = 120 * np.exp(-((xs - x) ** 2 + (ys - y) ** 2) / (2 * 3.0**2))
        residue = rng.uniform(-2, 2, size=(size, size, 3))
        structure.append(background)
        cross.append(background + blob[..., None] + residue)
    return to_uint8(np.stack(structure)), to_uint8(np.stack(cross)), truth


def to_uint8(clip):
    return np.clip(np.round(clip), 0, 255).astype(np.uint8)


def test_sample_indices_span_the_clip():
    np.testing.assert_array_equal(sample_indices(16, 6), [0, 3, 6, 9, 12, 15])


def test_trajectory_follows_moving_blob():
    structure, cross, truth = moving_blob_clips()
    result = analyze_cross_recon(structure, cross)
    error = trajectory_error(result.trajectory, truth)
    assert error.mean < 1.0
    assert error.max < 2.0


def test_trajectory_is_nan_where_nothing_changed():
    diff = np.zeros((2, 8, 8))
    diff[1, 2, 5] = 3.0
    trajectory = estimate_trajectory(diff)
    assert np.isnan(trajectory[0]).all()
    np.testing.assert_allclose(trajectory[1], [5.0, 2.0])  # (x, y)


def test_trajectory_error_known_offset_and_nan_frames():
    truth = np.zeros((4, 2))
    estimated = truth + [3.0, 4.0]
    estimated[2] = np.nan
    error = trajectory_error(estimated, truth)
    assert error.mean == pytest.approx(5.0) and error.max == pytest.approx(5.0)
    with pytest.raises(ValueError):
        trajectory_error(np.full((2, 2), np.nan), truth[:2])


def test_summary_maps_are_mean_and_max_over_time():
    structure, cross, _ = moving_blob_clips(steps=4)
    result = analyze_cross_recon(structure, cross, n_frames=3)
    np.testing.assert_allclose(result.mean_map, result.diff.mean(axis=0))
    assert result.max_map.max() > 100 and result.mean_map.max() < result.max_map.max()


def test_mask_fraction_of_change_inside_mask_beats_shuffled_baseline():
    rng = np.random.default_rng(0)
    diff = np.zeros((48, 48))
    mask = np.zeros((48, 48), bool)
    mask[10:20, 5:15] = True
    diff[mask] = rng.uniform(5, 10, mask.sum())
    observed = mask_fraction(diff, mask)
    baseline = shuffled_mask_baseline(diff, mask, rng, n=200)
    assert observed == pytest.approx(1.0)
    assert baseline.shape == (200,)
    assert baseline.mean() < 0.2
    assert (baseline < observed - 1e-9).mean() > 0.9  # only near-zero shifts land back on the change


def test_per_frame_mask_fraction_follows_a_moving_region():
    # Change that follows a moving square frame by frame: per-frame masks catch all of it, while a
    # square fixed at the first position catches one frame's worth, and shifted copies of the
    # moving masks (one shift for every frame) catch little.
    rng = np.random.default_rng(0)
    masks = np.zeros((6, 40, 40), bool)
    for t in range(6):
        masks[t, 5:11, 4 + 6 * t : 10 + 6 * t] = True
    diff = np.where(masks, 50.0, 0.0)
    assert mask_fraction(diff, masks) == pytest.approx(1.0)
    assert mask_fraction(diff, np.repeat(masks[:1], 6, axis=0)) == pytest.approx(1 / 6)
    baseline = shuffled_mask_baseline(diff, masks, rng, n=100)
    assert baseline.mean() < 0.15
    with pytest.raises(ValueError, match="differ in shape"):
        mask_fraction(diff, masks[0])


def test_mask_fraction_of_uniform_change_is_mask_area():
    mask = np.zeros((10, 10), bool)
    mask[:, :3] = True
    assert mask_fraction(np.ones((10, 10)), mask) == pytest.approx(0.3)
    baseline = shuffled_mask_baseline(np.ones((10, 10)), mask, np.random.default_rng(0), n=20)
    np.testing.assert_allclose(baseline, 0.3)  # a shift keeps the mask's area


def test_sign_test_counts_demos_above_their_own_baseline_and_skips_undefined_ones():
    fractions = np.array([0.30, 0.25, 0.20, np.nan, 0.10])
    baselines = np.array([0.20, 0.20, 0.20, 0.20, 0.15])  # a tie is not a win
    test = sign_test(fractions, baselines)
    assert (test.wins, test.n) == (2, 4)
    assert test.p_value == pytest.approx(11 / 16)  # P(X >= 2), X ~ Binomial(4, 1/2)
    assert sign_test(np.full(10, 0.3), np.full(10, 0.2)).p_value == pytest.approx(0.5**10)
    with pytest.raises(ValueError, match="no demo"):
        sign_test(np.array([np.nan]), np.array([0.2]))
    with pytest.raises(ValueError, match="baselines"):
        sign_test(np.zeros(3), np.zeros(2))


def test_heatmap_overlay_is_red_where_change_is_large_and_blue_where_none():
    frame = np.full((4, 4, 3), 128, np.uint8)
    diff = np.zeros((4, 4))
    diff[0, 0] = 10.0
    out = heatmap_overlay(frame, diff, vmax=10.0)
    assert out.shape == frame.shape and out.dtype == np.uint8
    assert out[0, 0, 0] > out[0, 0, 2]  # hot: more red than blue (RGB order)
    assert out[3, 3, 2] > out[3, 3, 0]  # cold: more blue than red


def test_plot_cross_recon_writes_png_and_per_frame_csv(tmp_path):
    structure, cross, truth = moving_blob_clips(steps=10, size=32)
    motion = cross.copy()
    files = plot_cross_recon(structure, motion, cross, tmp_path)
    assert files.png.read_bytes()[:4] == b"\x89PNG"
    data = pd.read_csv(files.csv)
    assert len(data) == 10 and data["shown"].sum() == 6
    assert np.linalg.norm(data[["x", "y"]].to_numpy() - truth, axis=1).max() < 2.0


def test_mismatched_clips_are_rejected():
    with pytest.raises(ValueError, match="differ in shape"):
        analyze_cross_recon(np.zeros((3, 8, 8, 3), np.uint8), np.zeros((3, 8, 9, 3), np.uint8))


def test_dilate_grows_a_mask_by_its_radius_in_every_frame():
    mask = np.zeros((2, 9, 9), bool)
    mask[0, 4, 4] = True
    mask[1, 0, 8] = True
    grown = dilate(mask, 1)
    assert grown[0].sum() == 9 and grown[0, 3:6, 3:6].all()  # a point becomes a 3x3 square
    assert grown[1].sum() == 4 and grown[1, :2, 7:].all()  # clipped at the corner, not wrapped
    np.testing.assert_array_equal(dilate(mask, 0), mask)
    assert dilate(mask[0], 2).sum() == 25  # one (H, W) frame works too
    with pytest.raises(ValueError, match="radius"):
        dilate(mask, -1)


def test_a_blurred_change_around_the_mask_is_caught_by_the_grown_mask():
    # A square drawn with a one-pixel halo: the mask itself holds only part of the change, the
    # mask grown by one pixel holds all of it.
    mask = np.zeros((20, 20), bool)
    mask[8:12, 8:12] = True
    diff = np.where(dilate(mask, 1), 10.0, 0.0)
    assert mask_fraction(diff, mask) == pytest.approx(16 / 36)
    assert mask_fraction(diff, dilate(mask, 1)) == pytest.approx(1.0)
