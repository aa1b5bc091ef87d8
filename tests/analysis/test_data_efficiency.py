"""The data-efficiency figure pools every suite's episodes per (variant, demos) point."""

from __future__ import annotations

import pandas as pd
import pytest

from cowvla._analysis.data_efficiency import average_success, plot_data_efficiency
from cowvla._analysis.tables import wilson_interval


def _long() -> pd.DataFrame:
    rows = []
    for variant, rates in (("wo_la", (2, 10)), ("motion_cot", (6, 16))):
        for demos, successes in zip((5, 100), rates):
            for suite in ("spatial", "goal"):
                rows.append({"ablation": variant, "finetune.demos_per_task": demos, "suite": suite,
                             "successes": successes, "n": 20})
    return pd.DataFrame(rows)


def test_points_pool_suites_with_wilson_intervals():
    data = average_success(_long(), "finetune.demos_per_task", "ablation")
    row = data[(data.ablation == "motion_cot") & (data["finetune.demos_per_task"] == 5)].iloc[0]
    assert (row.successes, row.n, row.success) == (12, 40, 0.3)
    assert (row.ci_low, row.ci_high) == pytest.approx(wilson_interval(12, 40))
    assert len(data) == 4


def test_figure_and_its_data_are_written(tmp_path):
    files = plot_data_efficiency(_long(), "finetune.demos_per_task", "ablation", tmp_path, "data_efficiency")
    assert files.png.stat().st_size > 1000
    assert pd.read_csv(files.csv).success.tolist() == [0.3, 0.8, 0.1, 0.5]
