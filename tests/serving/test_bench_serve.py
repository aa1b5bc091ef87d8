"""``cowvla bench serve``: the served rows and the in-process row come from one run, side by side (slow tier)."""

from __future__ import annotations

import pytest

from cowvla.commands.bench_serve import bench_serve_command


@pytest.mark.slow  # a `cowvla serve` child process: interpreter start and model load
def test_bench_serve_reports_each_client_count_beside_in_process(chain):
    result = bench_serve_command([f"checkpoint={chain['pixel_bc']}", "device=cpu", "--clients", "1,2",
                                  "--decisions", "3", "--warmup", "1"])
    assert result["policy"] == "pixel_bc" and result["views"] == ["image"] and result["image_size"] == 32
    local = result["in_process"]
    assert local["decisions"] == 3 and 0 < local["p50_ms"] <= local["p99_ms"]
    assert set(result["served"]) == {"clients=1", "clients=2"}
    for clients, row in zip((1, 2), result["served"].values()):
        assert row["decisions"] == 3 * clients and 0 < row["p50_ms"] <= row["p99_ms"]
        assert row["vs_in_process"] == pytest.approx(row["decisions_per_s"] / local["decisions_per_s"])
