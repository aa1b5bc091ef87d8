import numpy as np
import pytest

from analysis.policy_probes import TARGETS, ProbeStates, fit_probes, one_hot, plot_probes


def _states(features: np.ndarray, targets: np.ndarray) -> ProbeStates:
    episode = np.repeat(np.arange(len(targets) // 4), 4)  # four states per episode
    return ProbeStates({"state": features}, targets, episode)


def test_probes_read_targets_that_are_linear_in_the_features_and_not_from_noise():
    rng = np.random.default_rng(0)
    targets = rng.uniform(0, 1, (240, 8))
    linear = targets @ rng.normal(size=(8, 32)) + 0.01 * rng.normal(size=(240, 32))
    table = fit_probes(_states(linear, targets))
    assert set(table["target"]) == set(TARGETS) and (table["r2"] > 0.95).all()
    assert (table["error"] < table["mean_error"]).all()
    noise = fit_probes(_states(rng.normal(size=(240, 32)), targets))
    assert (noise["r2"] < 0.2).all()
    # held-out states come from held-out episodes: one in three
    assert noise["n_test"].iloc[0] == 4 * len(range(0, 60, 3))


def test_probes_need_episodes_on_both_sides_and_plot_every_target(tmp_path):
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="cannot be split 1 in 3"):
        fit_probes(ProbeStates({"state": rng.normal(size=(4, 3))}, rng.normal(size=(4, 8)), np.zeros(4, int)))
    table = fit_probes(_states(rng.normal(size=(48, 5)), rng.normal(size=(48, 8))))
    files = plot_probes(table, tmp_path)
    assert files.png.stat().st_size > 0 and len(files.csv.read_text().splitlines()) == 1 + len(TARGETS)


def test_one_hot_marks_each_cell_code():
    out = one_hot(np.array([[2, 0], [1, 1]]), codebook_size=3)
    np.testing.assert_array_equal(out, [[0, 0, 1, 1, 0, 0], [0, 1, 0, 0, 1, 0]])

