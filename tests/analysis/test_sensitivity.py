import itertools

import numpy as np
import pandas as pd
import pytest

from cowvla._analysis.sensitivity import best_setting, plot_sensitivity, sensitivity_curves, suite_means

SUITES = ["spatial", "object", "goal", "long"]


def grid(ns=(1, 2, 3, 4, 5), las=(5, 10, 20, 25), seeds=2):
    """An inverted-U surface peaking at (N=2, l_a=10), one offset per suite, two seeds each."""
    rows = []
    for n, la, (s, suite), seed in itertools.product(ns, las, enumerate(SUITES), range(seeds)):
        success = 0.95 - 0.03 * (n - 2) ** 2 - 0.0004 * (la - 10) ** 2 - 0.02 * s + (0.01 if seed else -0.01)
        rows.append(dict(N=n, l_a=la, suite=suite, success=success))
    return pd.DataFrame(rows)


def test_best_setting_is_the_planted_peak():
    assert best_setting(grid()) == (2, 10)


def test_curves_slice_through_the_best_cell_and_average_suites():
    curves = sensitivity_curves(grid())
    assert (curves.N, curves.l_a) == (2, 10)
    assert sorted(curves.vs_N["N"].unique()) == [1, 2, 3, 4, 5]
    assert set(curves.vs_N["suite"]) == {*SUITES, "Average"}
    at_peak = curves.vs_N[curves.vs_N["N"] == 2].set_index("suite")["success"]
    assert at_peak["spatial"] == pytest.approx(0.95)  # seeds ±0.01 average out
    assert at_peak["Average"] == pytest.approx(at_peak[SUITES].mean())
    average = curves.vs_l_a[curves.vs_l_a["suite"] == "Average"].set_index("l_a")["success"]
    assert average.idxmax() == 10


def test_explicit_slice_and_cross_shaped_grid():
    cross = pd.concat([grid(ns=(1, 2, 3, 4, 5), las=(10,)), grid(ns=(2,), las=(5, 20, 25))])
    curves = sensitivity_curves(cross, l_a=10)
    assert len(curves.vs_N) == 5 * 5 and len(curves.vs_l_a) == 4 * 5
    with pytest.raises(ValueError, match="no runs"):
        sensitivity_curves(cross, l_a=7)


def test_suite_means_pool_repeats():
    means = suite_means(grid(ns=(2,), las=(10,)))
    assert len(means) == 5
    np.testing.assert_allclose(means.set_index("suite").loc["spatial", "success"], 0.95)


def test_plot_writes_png_and_csv(tmp_path):
    files = plot_sensitivity(grid(), tmp_path)
    assert files.png.read_bytes()[:4] == b"\x89PNG"
    data = pd.read_csv(files.csv)
    assert set(data["panel"]) == {"vs_N", "vs_l_a"}
    assert (data.loc[data["panel"] == "vs_N", "l_a"] == 10).all()
    assert len(data) == (5 + 4) * 5
