"""``cowvla bench stages``: the chain serial and side by side from the same data, with the ratio."""

from __future__ import annotations

import json

import pytest

from cowvla.cli import main
from tests.conftest import SMOKE, run_cli


def test_an_unknown_target_is_one_line_and_exit_2(capsys, tmp_path):
    assert main(["bench", "stages", "--target", "nope", *SMOKE, f"paths.root={tmp_path}"]) == 2
    assert "expected one of data, vq" in capsys.readouterr().err


@pytest.mark.slow
def test_both_modes_build_the_same_stages_and_leave_nothing_behind(tmp_path):
    result = run_cli("bench", "stages", *SMOKE, "+ablation=motion_cot", "threads=2", f"paths.root={tmp_path}")
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout[result.stdout.index("{"):])
    assert report["target"] == "pretrain" and report["threads"] == 2
    built = {"vq", "lme", "latents/pretrain", "pretrain"}  # pre-training reads no actions: no FAST
    assert set(report["serial"]["stages_s"]) == set(report["concurrent"]["stages_s"]) == built
    assert report["serial_over_concurrent"] == pytest.approx(report["serial"]["wall_s"] / report["concurrent"]["wall_s"],
                                                             rel=0.01)
    assert not list(tmp_path.glob("bench-stages-*"))  # its roots are temporary
