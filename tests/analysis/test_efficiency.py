import pandas as pd
import pytest

from cowvla._analysis.efficiency import pareto_front, plot_efficiency

# shaped like Fig. 6: UniVLA slowest and largest, LAPA fastest but weakest
RUNS = pd.DataFrame(
    [
        ("UniVLA style", "world model", 20.0, 0.942, 60.0),
        ("CoT-VLA style", "world model", 35.0, 0.924, 45.0),
        ("LAPA style", "latent action", 90.0, 0.716, 20.0),
        ("villa-X style", "latent action", 70.0, 0.812, 25.0),
        ("motion", "ours", 80.0, 0.936, 22.0),
        ("motion & cot", "ours", 40.0, 0.947, 40.0),
    ],
    columns=["variant", "family", "tokens_per_s", "success", "peak_mem_gb"],
)


def test_pareto_front_drops_dominated_variants():
    front = pareto_front(RUNS, "tokens_per_s", "success")
    assert RUNS.loc[front, "variant"].tolist() == ["LAPA style", "motion", "motion & cot"]


def test_plot_writes_png_and_csv_with_memory_proportional_bubbles(tmp_path):
    files = plot_efficiency(RUNS, tmp_path, max_bubble=1000.0)
    assert files.png.read_bytes()[:4] == b"\x89PNG"
    data = pd.read_csv(files.csv)
    assert data["bubble_area"].max() == pytest.approx(1000.0)
    ratio = data["bubble_area"] / data["peak_mem_gb"]
    assert ratio.min() == pytest.approx(ratio.max())
    assert data["pareto"].sum() == 3


def test_samples_per_s_is_accepted_and_unknown_family_rejected(tmp_path):
    files = plot_efficiency(RUNS.rename(columns={"tokens_per_s": "samples_per_s"}), tmp_path)
    assert "samples_per_s" in pd.read_csv(files.csv).columns
    with pytest.raises(ValueError, match="families"):
        plot_efficiency(RUNS.assign(family="diffusion"), tmp_path)
    with pytest.raises(ValueError, match="tokens_per_s"):
        plot_efficiency(RUNS.drop(columns="tokens_per_s"), tmp_path)
