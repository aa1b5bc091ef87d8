"""The whole chain on a dataset imported from files in LIBERO's layout: both views in every keyframe.

The chain is built up to finetune (what needs no simulator); the trained policy is then driven
with LIBERO-shaped observations (both views) to show the live path reads the two views the
training sequences hold. Without the LIBERO simulator (`.[libero]`), `cowvla train` itself stops
after finetune and says how to evaluate the checkpoint.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cowvla.artifacts import Artifact
from cowvla.benchmarks import TaskSpec, get_benchmark
from cowvla.benchmarks.libero_format import LiberoObservation
from cowvla.cli import main
from cowvla.config.compose import compose
from cowvla.stages.finetune import load_policy
from cowvla.stages.pipeline import run_pipeline
from cowvla.stages.vq import load_tokens
from tests.benchmarks.libero_files import write_libero_file
from tests.conftest import SMOKE

SPATIAL = "pick up the black bowl and place it on the plate"
OBJECT = "pick up the ketchup and place it in the basket"
SIMULATOR_MISSING = get_benchmark(compose(["benchmark=libero_mixed"]).benchmark).simulator_missing()


def _common(root: Path) -> list[str]:
    return [*SMOKE, "benchmark=libero_mixed", f"data.source={root / 'ds'}", "+ablation=motion_cot",
            f"paths.root={root / 'out'}", "finetune.curve_every=0"]


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("libero")
    write_libero_file(root / "in" / "libero_spatial", SPATIAL, demos=(0, 3), steps=40, seed=1)
    write_libero_file(root / "in" / "libero_object", OBJECT, "libero_object", demos=(1, 2), steps=40, seed=2)
    assert main(["data", "import", "libero", str(root / "in" / "libero_spatial"), str(root / "in" / "libero_object"),
                 "--out", str(root / "ds")]) == 0
    return root


@pytest.fixture(scope="module")
def trained(root: Path) -> dict:
    return {views: run_pipeline(compose([*_common(root), f"benchmark.views={views}"]), target="finetune")["finetune"].artifact.path
            for views in ("[agentview,wrist]", "[agentview]")}


def test_every_keyframe_holds_both_views(trained):
    both, one = trained["[agentview,wrist]"], trained["[agentview]"]
    assert json.loads((both / "vla.json").read_text())["views"] == ["agentview", "wrist"]
    vq = Artifact.at(both, "finetune", "test").input("vq").path
    main_ids, wrist_ids = load_tokens(vq, "demos"), load_tokens(vq, "demos", "wrist")
    assert main_ids.shape == wrist_ids.shape and main_ids.shape[0] == 2 * 40  # smoke: 1 demo per task
    assert not np.array_equal(main_ids, wrist_ids)
    metric = lambda path: json.loads((path / "manifest.json").read_text())["metrics"]["mean_sequence_length"]
    tokens_per_image = main_ids.shape[1]
    n_keyframes = compose(["preset=smoke"]).finetune.n_keyframes
    assert metric(both) - metric(one) == n_keyframes * (tokens_per_image + 2)  # one more boi … eoi per keyframe


def test_the_policy_reads_both_live_views_and_sends_7d_actions(trained):
    cfg = compose(["benchmark=libero_mixed", "preset=smoke"])
    policy = load_policy(Artifact.at(trained["[agentview,wrist]"], "finetune", "test"), benchmark=get_benchmark(cfg.benchmark))
    tasks = [TaskSpec("spatial", 0, "bowl", SPATIAL, (), 220, 0), TaskSpec("object", 0, "ketchup", OBJECT, (), 280, 1)]
    policy.reset(tasks)
    rng = np.random.default_rng(0)
    size = cfg.benchmark.image_size
    obs = LiberoObservation(rng.integers(0, 256, (2, size, size, 3), dtype=np.uint8),
                            rng.integers(0, 256, (2, size, size, 3), dtype=np.uint8), np.zeros((2, 5), np.float32),
                            np.zeros(2, dtype=np.int64))
    action = policy.act(obs)
    assert action.shape == (2, 7) and np.isfinite(action).all() and (np.abs(action) <= 1).all()
    assert [len(k[-1]) for k in policy.keyframes] == [2, 2]  # both views' ids in the keyframe
    with pytest.raises(Exception, match="trained on camera views"):
        one_view = compose(["benchmark=libero_mixed", "benchmark.views=[agentview]"]).benchmark
        load_policy(Artifact.at(trained["[agentview,wrist]"], "finetune", "test"), benchmark=get_benchmark(one_view))


@pytest.mark.skipif(SIMULATOR_MISSING is None, reason="the LIBERO simulator is installed: cowvla train goes on to evaluate in it")
def test_train_without_the_simulator_stops_after_finetune_and_names_the_checkpoint(root, trained, capsys):
    assert main(["train", *_common(root)]) == 0  # every stage reused from the fixture
    out = capsys.readouterr().out
    checkpoint = trained["[agentview,wrist]"]
    assert "the LIBERO simulator (import name 'libero') is not installed" in out and "reused: data, vq" in out
    assert f"cowvla eval benchmark=libero_mixed checkpoint={checkpoint}" in out
