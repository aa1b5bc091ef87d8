import pandas as pd
import pytest

from cowvla._analysis.tables import best_mask, format_cells, success_table, to_latex, to_markdown, wilson_interval, write_table


def long_results():
    """Two variants × two suites, the first run as two seeds that must be pooled."""
    return pd.DataFrame(
        [
            ("motion", "spatial", 230, 250),
            ("motion", "spatial", 250, 250),  # second seed: 480/500 = 0.960
            ("motion", "object", 490, 500),  # 0.980
            ("motion & cot", "spatial", 474, 500),  # 0.948
            ("motion & cot", "object", 487, 500),  # 0.974
        ],
        columns=["variant", "suite", "successes", "n"],
    )


@pytest.mark.parametrize(
    "successes, n, expected",
    [(0, 10, (0.0, 0.2775)), (5, 10, (0.2366, 0.7634)), (10, 10, (0.7225, 1.0)), (81, 263, (0.2553, 0.3662))],
)
def test_wilson_interval_matches_published_values(successes, n, expected):
    assert wilson_interval(successes, n) == pytest.approx(expected, abs=1e-4)


def test_wilson_interval_rejects_impossible_counts():
    with pytest.raises(ValueError):
        wilson_interval(3, 2)
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def test_cells_pool_seeds_and_average_pools_episodes():
    table = success_table(long_results())
    assert table.columns == ["spatial", "object", "Average"]
    cells = format_cells(table).set_index("variant")
    low, high = wilson_interval(480, 500)
    assert cells.loc["motion", "spatial"] == f"0.960 [{low:.2f}, {high:.2f}]"
    assert table.rate.loc[0, "Average"] == pytest.approx((480 + 490) / 1000)
    assert table.rate.loc[1, "Average"] == pytest.approx((474 + 487) / 1000)


def test_best_per_column_is_bold_in_markdown_and_latex():
    table = success_table(long_results())
    best = best_mask(table)
    assert best["spatial"].tolist() == [True, False]
    assert best["Average"].tolist() == [True, False]  # 0.970 vs 0.9605
    md = to_markdown(table).splitlines()
    assert md[0] == "| variant | spatial | object | Average |"
    assert md[2].startswith("| motion | **0.960** [")
    assert "**" not in md[3]
    tex = to_latex(table)
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    assert r"\begin{tabular}{lccc}" in tex
    assert r"motion \& cot & 0.948" in tex  # variant names are escaped, non-best cells plain
    assert r"\textbf{0.960}" in tex and r"\textbf{Average}" in tex


def test_ties_as_printed_are_all_bold():
    long = pd.DataFrame([("a", "s", 947, 1000), ("b", "s", 9471, 10000)], columns=["variant", "suite", "successes", "n"])
    assert best_mask(success_table(long))["s"].tolist() == [True, True]


def test_lambda_keys_missing_cells_and_raw_headers(tmp_path):
    long = pd.DataFrame(
        [(0.1, 0.01, "goal", 479, 500), (0.1, 0.01, "long", 463, 500), (1.0, 0.0, "goal", 475, 500)],
        columns=["lambda1", "lambda2", "suite", "successes", "n"],
    )
    table = success_table(long, row_keys=("lambda1", "lambda2"), suites=["goal", "long"])
    cells = format_cells(table)
    assert cells.loc[1, "long"] == "–" and cells.loc[1, "Average"] == "–"
    assert cells.loc[1, ["lambda1", "lambda2"]].tolist() == ["1.0", "0.0"]
    tex = to_latex(table, headers={"lambda1": r"$\lambda_1$", "lambda2": r"$\lambda_2$"})
    assert tex.splitlines()[2].startswith(r"$\lambda_1$ & $\lambda_2$ & goal & long")
    assert r"\begin{tabular}{llccc}" in tex

    files = write_table(table, tmp_path, "table4")
    numbers = pd.read_csv(files.csv)
    assert list(numbers.columns[:5]) == ["lambda1", "lambda2", "goal", "goal_low", "goal_high"]
    assert numbers.loc[0, "goal"] == pytest.approx(0.958)
    assert numbers["long"].isna().tolist() == [False, True]
    assert files.md.read_text() == to_markdown(table)
    assert files.tex.read_text() == to_latex(table)


def measures_long():
    """Two variants: the first over two suites (one without a place predicate), the second with
    a progress interval the summary clipped at 0."""
    columns = ["variant", "suite", "successes", "n", "progress", "progress_low", "progress_high", "progress_n",
               "distance", "distance_low", "distance_high", "distance_n", "grasp_successes", "grasp_n"]
    nan = float("nan")
    return pd.DataFrame(
        [
            ("motion", "spatial", 40, 100, 0.5, 0.4, 0.6, 100, 0.2, 0.15, 0.25, 100, 30, 50),
            ("motion", "object", 20, 100, 0.3, 0.22, 0.38, 100, nan, nan, nan, 0, 20, 50),
            ("wo_la", "spatial", 1, 100, 0.02, 0.0, 0.06, 100, nan, nan, nan, 0, 0, 0),
        ],
        columns=columns,
    )


def test_measures_pool_suites_by_episodes_and_grasps_by_counts(tmp_path):
    from cowvla._analysis.tables import measures_markdown, measures_table, write_measures

    table = measures_table(measures_long(), ["variant"]).set_index("variant")
    se = ((100 * 0.1 / 1.96) ** 2 + (100 * 0.08 / 1.96) ** 2) ** 0.5 / 200
    assert table.loc["motion", "progress"] == pytest.approx(0.4)
    assert table.loc["motion", ["progress_low", "progress_high"]].tolist() == pytest.approx([0.4 - 1.96 * se, 0.4 + 1.96 * se])
    assert table.loc["motion", ["grasp", "grasp_low", "grasp_high"]].tolist() == pytest.approx([0.5, *wilson_interval(50, 100)])
    # the suite without a place predicate has no distance: the row's is the other suite's alone
    assert table.loc["motion", ["distance", "distance_low", "distance_high"]].tolist() == pytest.approx([0.2, 0.15, 0.25])
    # a clipped lower bound: the upper side gives the half-width back, and the pooled one is clipped again
    assert table.loc["wo_la", ["progress_low", "progress_high"]].tolist() == pytest.approx([0.0, 0.06])
    md = measures_markdown(measures_table(measures_long(), ["variant"]), ["variant"]).splitlines()
    assert md[0] == "| variant | progress | grasp | final distance |"
    assert md[3] == "| wo_la | 0.020 [0.00, 0.06] | – | – |"
    csv, written = write_measures(measures_long(), ["variant"], tmp_path, "t")
    assert written.read_text().splitlines() == md
    assert pd.read_csv(csv).columns[0] == "variant"
    numeric = measures_long().assign(variant=[2, 2, 5])  # integer keys print as integers
    assert measures_markdown(measures_table(numeric, ["variant"]), ["variant"]).splitlines()[3].startswith("| 5 | 0.020")


def test_seed_spread_takes_each_seeds_pooled_rate_and_skips_single_seed_rows(tmp_path):
    from cowvla._analysis.tables import seed_spread_markdown, seed_spread_table, write_seed_spread

    long = pd.DataFrame(
        [
            ("motion", 0, "spatial", 30, 100), ("motion", 0, "object", 50, 100),  # seed 0: 80/200 = 0.40
            ("motion", 2, "spatial", 20, 100), ("motion", 2, "object", 40, 100),  # seed 2: 0.30
            ("motion", 1, "spatial", 10, 50), ("motion", 1, "object", 15, 50),    # seed 1: 0.25, fewer episodes
            ("wo_la", 0, "spatial", 5, 100), ("wo_la", 0, "object", 7, 100),     # one seed: no spread
        ],
        columns=["variant", "seed", "suite", "successes", "n"],
    )
    table = seed_spread_table(long, ["variant"])
    assert table["variant"].tolist() == ["motion"]
    row = table.iloc[0]
    assert (row["seeds"], row["episodes"]) == ("0,1,2", "200,100,200")  # sorted by seed
    assert [float(r) for r in row["rates"].split(",")] == pytest.approx([0.40, 0.25, 0.30])
    assert row["mean"] == pytest.approx(0.95 / 3)
    assert row["std"] == pytest.approx(pd.Series([0.40, 0.25, 0.30]).std(ddof=1))
    assert (row["min"], row["max"]) == pytest.approx((0.25, 0.40))
    md = seed_spread_markdown(table, ["variant"]).splitlines()
    assert md[0] == "| variant | seed: success (episodes) | mean ± std over seeds | range |"
    assert md[2] == "| motion | 0: 0.400 (200), 1: 0.250 (100), 2: 0.300 (200) | 0.317 ± 0.076 | 0.250 – 0.400 |"
    csv, written = write_seed_spread(long, ["variant"], tmp_path, "t")
    assert written.read_text().splitlines() == md and pd.read_csv(csv)["mean"].tolist() == pytest.approx([0.95 / 3])
    # nothing to spread: no file at all, rather than an empty table
    assert write_seed_spread(long[long["seed"] == 0], ["variant"], tmp_path / "none", "t") is None
    assert not (tmp_path / "none").exists()
    with pytest.raises(ValueError, match="seed is a row key"):
        seed_spread_table(long, ["variant", "seed"])
