"""`scripts/gpu_check.sh` runs end to end (slow tier). Here it runs with DEVICE=cpu at the smoke
preset, which checks every command and override it uses; it has not run on a GPU in CI."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.slow


def test_gpu_check_script_benches_and_fine_tunes(tmp_path):
    cowvla = Path(sys.executable).with_name("cowvla")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "WANDB_SILENT": "true", "DEVICE": "cpu", "PRESET": "smoke",
           "FT_PRESET": "smoke", "FT_STEPS": "4", "LAYERS": "1", "BATCH": "2", "EVAL_ENVS": "4",
           "COWVLA": str(cowvla)}
    done = subprocess.run(["bash", str(REPO / "scripts" / "gpu_check.sh"), str(tmp_path)], capture_output=True,
                          text=True, timeout=400, env=env, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    bench = json.loads(next((tmp_path / "runs").glob("*-bench-*/bench_train.json")).read_text())
    assert [(r["variant"], r["stage"]) for r in bench["rows"]] == [("motion_cot", "pretrain"), ("motion_cot", "finetune")]
    assert all(r["batch_size"] == 2 and r["mfu"] > 0 for r in bench["rows"])
    assert "[ran   ] finetune" in done.stdout and "success" in done.stdout
