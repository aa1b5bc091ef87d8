"""A plain, non-editable ``pip install .`` finds conf/, sweeps/, analysis/ and its Hydra plugins (slow)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

pytestmark = pytest.mark.slow

# Hydra's own plugin scan, as `cowvla sweep` triggers it.
SWEEPERS_PROBE = ("from hydra.core.plugins import Plugins; from hydra.plugins.sweeper import Sweeper;"
                  "print(' '.join(p.__name__ for p in Plugins.instance().discover(Sweeper)))")


def test_non_editable_install_ships_configs_and_sweeps(tmp_path: Path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(target), str(REPO)], check=True, timeout=300, cwd=tmp_path)
    env = {**os.environ, "PYTHONPATH": str(target)}
    probe = ("import cowvla, hydra_plugins.cowvla_sweepers.list_sweeper as s; from cowvla.paths import *;"
             "import cowvla._analysis.registry as analyses;"
             "print(cowvla.__file__); print(config_dir()); print(analyses.__file__); print(sweeps_dir()); print(ablation_names());"
             "print(sweep_names());" + SWEEPERS_PROBE)
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, cwd=tmp_path, check=True).stdout
    lines = out.splitlines()
    assert all(line.startswith(str(target)) for line in lines[:4]), out
    assert "motion_cot" in lines[4] and "lambda_grid" in lines[5]
    assert {"ListSweeper", "OptunaSweeper"} <= set(lines[6].split()), out
    # analysis/ ships inside cowvla; no top-level package of a name another distribution may use
    assert sorted(p.name for p in target.iterdir() if not p.name.endswith(".dist-info")) == ["bin", "cowvla", "hydra_plugins"]
    helps = subprocess.run([sys.executable, "-m", "cowvla.cli", "sweep", "--help"], capture_output=True, text=True,
                           env=env, cwd=tmp_path)
    assert helps.returncode == 0 and "lambda_grid" in helps.stdout
    helps = subprocess.run([sys.executable, "-m", "cowvla.cli", "analyze", "--help"], capture_output=True, text=True,
                           env=env, cwd=tmp_path)
    assert helps.returncode == 0 and "motion-clusters" in helps.stdout
