"""`cowvla data import libero`: LIBERO's HDF5 demos -> our LeRobot v3.0 layout, round-tripped."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from cowvla.benchmarks.libero_format import upright
from cowvla.cli import main
from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset
from cowvla.benchmarks.libero_import import import_libero, is_noop
from tests.benchmarks.libero_files import write_libero_file

SPATIAL = "pick up the black bowl next to the plate and place it on the plate"
OBJECT = "pick up the ketchup and place it in the basket"


def _demo(path: Path, k: int) -> dict:
    with h5py.File(path, "r") as f:
        g = f[f"data/demo_{k}"]
        return {"actions": g["actions"][()], "agent": g["obs/agentview_rgb"][()], "wrist": g["obs/eye_in_hand_rgb"][()],
                "state": np.concatenate([g["obs/ee_pos"][()], g["obs/gripper_states"][()]], axis=1)}


def test_two_suites_round_trip_views_actions_instructions_and_boundaries(tmp_path: Path, capsys):
    spatial = write_libero_file(tmp_path / "libero_spatial", SPATIAL, demos=(0, 2, 10), steps=9, seed=1)
    obj = write_libero_file(tmp_path / "libero_object", OBJECT, "libero_object", demos=(3,), steps=7, seed=2)
    assert main(["data", "import", "libero", str(spatial), str(tmp_path / "libero_object"), "--out", str(tmp_path / "ds")]) == 0
    assert "imported 4 demos (34 frames, 2 tasks) from 2 file(s)" in capsys.readouterr().out

    ds = LeRobotDataset(tmp_path / "ds")
    assert ds.view_names == ["wrist"] and ds.fps == 20 and ds.tasks == [SPATIAL, OBJECT]
    assert ds.episode_lengths.tolist() == [9, 9, 9, 7]
    expected = [(spatial, 0), (spatial, 2), (spatial, 10), (obj, 3)]  # numeric order: demo_10 after demo_2
    for e, (path, k) in enumerate(expected):
        episode, raw = ds.episode(e), _demo(path, k)
        assert episode.seed == k and episode.suite == ("spatial" if path == spatial else "object")
        assert episode.instruction == (SPATIAL if path == spatial else OBJECT)
        np.testing.assert_array_equal(episode.frames, raw["agent"][:, ::-1, ::-1])  # turned 180 degrees
        np.testing.assert_array_equal(episode.views["wrist"], raw["wrist"][:, ::-1, ::-1])
        np.testing.assert_allclose(episode.actions, raw["actions"].astype(np.float32))
        np.testing.assert_allclose(episode.ee_pos, raw["state"].astype(np.float32))
    assert ds.features["observation.state"]["names"][:3] == ["ee_x", "ee_y", "ee_z"]


def test_upright_is_a_half_turn_that_undoes_itself():
    frames = np.random.default_rng(0).integers(0, 256, (2, 5, 7, 3), dtype=np.uint8)
    turned = upright(frames)
    np.testing.assert_array_equal(turned[:, 0, 0], frames[:, -1, -1])
    np.testing.assert_array_equal(upright(turned), frames)


def test_noops_are_dropped_and_counted_but_a_gripper_change_at_rest_is_kept(tmp_path: Path):
    path = write_libero_file(tmp_path, SPATIAL, demos=(0,), steps=10, noop_steps=(0, 4, 5))
    with h5py.File(path, "r+") as f:  # step 7: no arm motion, but the gripper command flips
        actions = f["data/demo_0/actions"]
        row = actions[7]
        row[:-1] = 0.0
        row[-1] = -actions[6][-1]
        actions[7] = row
    raw = _demo(path, 0)
    assert is_noop(raw["actions"]).tolist() == [t in (0, 4, 5) for t in range(10)]
    report = import_libero([path], tmp_path / "ds", drop_noops=True, progress=False)
    assert report.noops_dropped == 3
    episode = LeRobotDataset(tmp_path / "ds").episode(0)
    keep = [t for t in range(10) if t not in (0, 4, 5)]
    np.testing.assert_allclose(episode.actions, raw["actions"][keep].astype(np.float32))
    np.testing.assert_array_equal(episode.frames, upright(raw["agent"][keep]))


def test_the_files_language_wins_over_its_name_and_the_importer_says_so(tmp_path: Path):
    path = write_libero_file(tmp_path, SPATIAL, name="KITCHEN_SCENE3_put the bowl on the stove")
    report = import_libero([path], tmp_path / "ds", progress=False)
    assert LeRobotDataset(tmp_path / "ds").tasks == [SPATIAL]
    assert len(report.notes) == 1 and "differs from its file name ('put the bowl on the stove')" in report.notes[0]
    same = write_libero_file(tmp_path / "b", SPATIAL, name="KITCHEN_SCENE3_" + SPATIAL)
    assert import_libero([same], tmp_path / "ds2", progress=False).notes == []


@pytest.mark.parametrize("flaw", ["missing_key", "other_size"])
def test_a_failed_import_leaves_nothing_behind(tmp_path: Path, flaw: str):
    good = write_libero_file(tmp_path / "in", SPATIAL)
    bad = write_libero_file(tmp_path / "in", OBJECT, seed=3, size=16 if flaw == "other_size" else 32)
    if flaw == "missing_key":
        with h5py.File(bad, "r+") as f:
            del f["data/demo_1/obs/eye_in_hand_rgb"]
    expected = "demo_1/obs/eye_in_hand_rgb missing" if flaw == "missing_key" else "frames of 16x16; expected 32x32"
    (tmp_path / "out").mkdir()
    with pytest.raises(DatasetError, match=expected):
        import_libero([good, bad], tmp_path / "out" / "ds", progress=False)
    assert list((tmp_path / "out").iterdir()) == []


def test_the_data_stage_takes_the_configured_suites_first_demos_resized(tmp_path: Path):
    from cowvla.config.compose import compose
    from cowvla.benchmarks.libero_import import imported_splits

    write_libero_file(tmp_path / "in", SPATIAL, demos=(0, 1, 2), steps=6, seed=1, size=48)
    write_libero_file(tmp_path / "in", OBJECT, "libero_object", demos=(0,), steps=6, seed=2, size=48)
    import_libero([tmp_path / "in"], tmp_path / "ds", progress=False)
    bench = compose(["benchmark=libero_spatial", "benchmark.demos_per_task=2", "benchmark.image_size=32"]).benchmark
    data = imported_splits(tmp_path / "ds", bench, ("agentview", "wrist"), progress=False)
    demos, video = data.splits["demos"], data.splits["video"]
    assert [(e.suite, e.seed) for e in demos] == [("spatial", 0), ("spatial", 1)] and data.instructions == [SPATIAL]
    assert demos[0].frames.shape == (6, 32, 32, 3) and demos[0].views["wrist"].shape == (6, 32, 32, 3)
    assert all(e.actions is None for e in video) and [e.length for e in video] == [6, 6]
    goal = compose(["benchmark=libero_goal"]).benchmark
    with pytest.raises(DatasetError, match=r"no episode of suites \['goal'\].*the dataset's suites: \['object', 'spatial'\]"):
        imported_splits(tmp_path / "ds", goal, ("agentview", "wrist"), progress=False)
