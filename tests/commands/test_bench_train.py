"""`cowvla bench train` on the smoke preset: the table, the JSON in the run folder, its sums, a lever compared."""

import json
from pathlib import Path

import pytest

from cowvla.cli import main


def test_bench_train_times_each_stage_of_each_variant_against_a_bare_loop(smoke_overrides, tmp_path, capsys):
    code = main(["bench", "train", "--variants", "wo_la,motion_cot", "--steps", "3", "--warmup", "1",
                 "--profile", "--eval-envs", "6", "--compare", "perf.prefetch=true,perf.cpu_bf16=true", "threads=1", *smoke_overrides])
    out = capsys.readouterr().out
    assert code == 0
    path = Path(out.split("bench: ", 1)[1].split()[0])
    result = json.loads(path.read_text())
    assert path.parent.parent == tmp_path / "runs"  # the bench's own tracked run folder
    # wo_la has no pre-training; motion_cot trains both stages
    assert [(r["variant"], r["stage"]) for r in result["rows"]] == [
        ("wo_la", "finetune"), ("motion_cot", "pretrain"), ("motion_cot", "finetune")]
    assert result["matmul_peak"]["dtype"] == "float32" and result["matmul_peak"]["flops_per_s"] > 0
    for r in result["rows"]:
        assert r["samples_per_s"] == pytest.approx(r["batch_size"] / r["step_s"])
        assert r["overhead"] == pytest.approx(r["step_s"] / r["bare_step_s"])
        assert r["mfu"] == pytest.approx(r["flops_per_step"] / r["step_s"] / result["matmul_peak"]["flops_per_s"])
        assert r["padding_fraction"] == pytest.approx(1 - r["mean_length"] / r["padded_length"])
        assert r["tokens_per_s"] == pytest.approx(r["mean_length"] * r["batch_size"] / r["step_s"])
        assert 0 < r["mfu"] < 1 and r["peak_memory_gb"] > 0
        spent = [op["self_cpu_ms"] for op in r["profile"]]
        assert spent and spent == sorted(spent, reverse=True)  # the top operators, costliest first
        # the lever's framework steps, timed in the same run on the same batches
        assert r["compare"] == "perf.prefetch=true,perf.cpu_bf16=true" and r["compare_speedup"] == pytest.approx(r["step_s"] / r["compare_step_s"])
        if r["stage"] == "finetune":  # its closed-loop policy decided for 6 environments at once
            assert r["eval_envs"] == 6 and r["decisions_per_s"] == pytest.approx(6 / r["decision_s"])
    # the pre-training sequence [T, v1, Q, vf] is shorter than fine-tuning's two keyframes + chunks
    rows = {(r["variant"], r["stage"]): r for r in result["rows"]}
    assert rows[("motion_cot", "pretrain")]["mean_length"] < rows[("motion_cot", "finetune")]["mean_length"]
    assert "fw/bare" in out and "matmul peak" in out
    assert "perf.prefetch=true,perf.cpu_bf16=true: motion_cot pretrain step" in out
