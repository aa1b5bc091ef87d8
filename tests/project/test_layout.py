"""The installed checkout: Hydra finds our sweepers without importing optuna, and a default
run's outputs land in one folder that holds no code."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from cowvla._analysis.registry import output_dir
from cowvla.config.compose import compose
from cowvla.stages.pipeline import runs_root, store_for
from tests.conftest import REPO

CODE_FOLDERS = ("cowvla", "analysis", "hydra_plugins", "conf", "sweeps", "tests")


def test_hydra_discovers_the_sweepers_without_importing_optuna(tmp_path: Path):
    probe = ("import sys; from hydra.core.plugins import Plugins; from hydra.plugins.sweeper import Sweeper;"
             "print(' '.join(p.__name__ for p in Plugins.instance().discover(Sweeper))); print('optuna' in sys.modules)")
    # Run outside the checkout, so only the editable install (not the working directory) is on the path.
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path, check=True).stdout
    names, optuna_loaded = out.splitlines()
    assert {"ListSweeper", "OptunaSweeper"} <= set(names.split())
    assert optuna_loaded == "False"


def test_default_outputs_lie_under_one_folder_that_holds_no_code():
    cfg = compose([])
    root = (REPO / cfg.paths.root).resolve()
    assert root.parent == REPO and root.name not in CODE_FOLDERS
    written = [store_for(cfg).root, runs_root(cfg), output_dir(cfg, "motion-clusters")]
    for path in written:
        assert (REPO / path).resolve().is_relative_to(root), path
    assert subprocess.run(["git", "check-ignore", "-q", str(root / "artifacts")], cwd=REPO).returncode == 0
