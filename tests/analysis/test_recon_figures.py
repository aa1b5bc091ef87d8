"""Fig. 3 (structure/motion reconstructions) and Fig. 5 (future frames)."""

import numpy as np
import pandas as pd
import pytest

from cowvla._analysis.future_frames import change_ratio, plot_future_frames
from cowvla._analysis.sm_recon import plot_sm_recon


def noisy(clip, scale, rng):
    return np.clip(clip.astype(np.float32) + rng.normal(scale=scale, size=clip.shape), 0, 255).astype(np.uint8)


def test_sm_recon_grid_ranks_panels_by_fidelity(tmp_path):
    rng = np.random.default_rng(0)
    original = rng.integers(0, 255, size=(8, 16, 16, 3), dtype=np.uint8)
    files = plot_sm_recon(original, noisy(original, 2, rng), noisy(original, 40, rng), noisy(original, 20, rng), tmp_path, frames=(1, -1))
    assert files.png.read_bytes()[:4] == b"\x89PNG"
    data = pd.read_csv(files.csv)
    assert len(data) == 8 and sorted(data["frame"].unique()) == [1, 7]
    psnr = data[data["frame"] == 1].set_index("panel")["psnr_db"]
    assert np.isinf(psnr["Orig."])
    assert psnr["Recon."] > psnr["S. Recon."] > psnr["M. Recon."]


def test_sm_recon_rejects_misaligned_clips(tmp_path):
    clip = np.zeros((4, 8, 8, 3), np.uint8)
    with pytest.raises(ValueError, match="differ in shape"):
        plot_sm_recon(clip, clip, clip[:3], clip, tmp_path)


def test_change_ratio_is_zero_for_frozen_and_one_for_true_prediction():
    rng = np.random.default_rng(0)
    initial = rng.integers(0, 255, size=(8, 8, 3), dtype=np.uint8)
    truth = 255 - initial
    assert change_ratio(initial, initial, truth) == 0.0
    assert change_ratio(initial, truth, truth) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        change_ratio(initial, truth, initial)


def test_future_frames_table_flags_a_method_that_predicts_no_change(tmp_path):
    rng = np.random.default_rng(1)
    initial = rng.integers(0, 255, size=(2, 12, 12, 3), dtype=np.uint8)
    truth = rng.integers(0, 255, size=(2, 12, 12, 3), dtype=np.uint8)
    predictions = {"world model": initial.copy(), "goal frame": noisy(truth, 30, rng), "ours": noisy(truth, 5, rng)}
    files = plot_future_frames(predictions, truth, tmp_path, initial=initial, tasks=["bowl", "sweep"])
    assert files.png.stat().st_size > 0
    data = pd.read_csv(files.csv)
    assert len(data) == 2 * 3 and list(data["method"].unique()) == list(predictions)
    by_method = data.groupby("method").mean(numeric_only=True)
    assert by_method.loc["world model", "change_ratio"] == 0.0
    assert by_method.loc["ours", "psnr_db"] > by_method.loc["goal frame", "psnr_db"] > by_method.loc["world model", "psnr_db"]


def test_future_frames_accepts_single_frames(tmp_path):
    truth = np.full((8, 8, 3), 200, np.uint8)
    files = plot_future_frames({"ours": truth}, truth, tmp_path)
    assert pd.read_csv(files.csv)["task"].tolist() == ["task 1"]
    with pytest.raises(ValueError, match="shape"):
        plot_future_frames({"ours": truth[:4]}, truth, tmp_path)
