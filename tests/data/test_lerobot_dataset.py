"""Writing episodes in the LeRobot v3.0 layout and reading them back, including bad datasets."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cowvla.data.episode import Episode
from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset, write_dataset

LENGTHS = (5, 7, 4)


@pytest.fixture
def written(tmp_path, make_episodes):
    episodes = make_episodes(LENGTHS)
    root = write_dataset(tmp_path / "ds", episodes, fps=10, progress=False)
    return root, episodes


def test_round_trip_is_exact(written):
    root, episodes = written
    dataset = LeRobotDataset(root)
    assert dataset.num_episodes == 3 and len(dataset) == sum(LENGTHS) and dataset.has_actions
    for i, expected in enumerate(episodes):
        got = dataset.episode(i)
        assert got.frames.dtype == np.uint8 and np.array_equal(got.frames, expected.frames)
        assert np.array_equal(got.actions, expected.actions)
        assert np.array_equal(got.ee_pos, expected.ee_pos)
        assert (got.instruction, got.task_index, got.suite, got.task_name) == (
            expected.instruction,
            expected.task_index,
            expected.suite,
            expected.task_name,
        )
        assert (got.success, got.seed) == (expected.success, expected.seed)
    assert dataset.instructions == [e.instruction for e in episodes]
    assert dataset.tasks == ["put block 0 in the bowl", "put block 1 in the bowl"]


def test_seeds_by_task_lists_each_task_initial_states_in_order(written):
    root, _ = written
    assert LeRobotDataset(root).seeds_by_task() == {0: [1000, 1002], 1: [1001]}
    episodes_path = root / "meta/episodes/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(episodes_path).drop_columns(["seed"]), episodes_path)
    with pytest.raises(DatasetError, match="meta/episodes: no 'seed' column"):
        LeRobotDataset(root).seeds_by_task()


def test_frames_reads_any_subset_in_order(written):
    root, episodes = written
    dataset = LeRobotDataset(root)
    indices = [6, 0, 3, 3]
    assert np.array_equal(dataset.frames(1, indices), episodes[1].frames[indices])
    with pytest.raises(IndexError):
        dataset.frames(1, [7])


def test_info_json_has_the_v3_keys(written):
    root, _ = written
    info = json.loads((root / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == 10 and info["total_episodes"] == 3 and info["total_frames"] == 16 and info["total_tasks"] == 2
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] is None and info["chunks_size"] == 1000 and info["splits"] == {"train": "0:3"}
    features = info["features"]
    assert features["observation.image"]["dtype"] == "image" and features["observation.image"]["shape"] == [6, 8, 3]
    assert features["action"] == {"dtype": "float32", "shape": [3], "names": ["action_0", "action_1", "action_2"], "fps": 10}
    assert features["observation.state"]["shape"] == [2]
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert features[key]["shape"] == [1]


def test_data_and_episode_tables_follow_lerobot(written):
    root, _ = written
    data = pq.read_table(root / "data/chunk-000/file-000.parquet")
    image_type = data.schema.field("observation.image").type
    assert [image_type.field(i).name for i in range(image_type.num_fields)] == ["bytes", "path"]
    assert data.column("observation.image")[0]["bytes"].as_py().startswith(b"\x89PNG")
    assert data.column("index").to_pylist() == list(range(16))
    assert data.column("frame_index").to_pylist() == [*range(5), *range(7), *range(4)]
    assert np.allclose(data.column("timestamp").to_numpy()[5:12], np.arange(7) / 10)

    episodes = pd.read_parquet(root / "meta/episodes/chunk-000/file-000.parquet")
    assert episodes["dataset_from_index"].tolist() == [0, 5, 12]
    assert episodes["dataset_to_index"].tolist() == [5, 12, 16]
    assert episodes["length"].tolist() == list(LENGTHS)
    assert [list(t) for t in episodes["tasks"]] == [["put block 0 in the bowl"], ["put block 1 in the bowl"], ["put block 0 in the bowl"]]
    assert episodes["success"].tolist() == [True, False, False] and episodes["seed"].tolist() == [1000, 1001, 1002]

    tasks = pd.read_parquet(root / "meta/tasks.parquet")
    assert tasks.index.name == "task" and tasks.loc["put block 1 in the bowl", "task_index"] == 1


def test_stats_quantiles_on_known_actions(tmp_path):
    # action dim 0 takes the values 0..99 once each, split over two episodes
    values = np.arange(100, dtype=np.float32)
    episodes = [
        Episode(
            frames=np.zeros((50, 4, 4, 3), np.uint8),
            instruction="",
            task_index=0,
            suite="play",
            task_name="play",
            actions=np.stack([part, -part], axis=1),
        )
        for part in (values[:50], values[50:])
    ]
    stats = LeRobotDataset(write_dataset(tmp_path / "ds", episodes, fps=5, progress=False)).stats["action"]
    # linear-interpolated quantiles of 0..99: q = p * 99
    assert np.allclose(stats["q01"], [0.99, -98.01]) and np.allclose(stats["q99"], [98.01, -0.99])
    assert np.allclose(stats["q50"], [49.5, -49.5]) and np.allclose(stats["q10"], [9.9, -89.1])
    assert np.allclose(stats["min"], [0, -99]) and np.allclose(stats["max"], [99, 0])
    assert np.allclose(stats["mean"], [49.5, -49.5]) and np.allclose(stats["std"], np.sqrt((100**2 - 1) / 12))
    assert stats["count"].tolist() == [100]


def test_action_free_split_stores_no_action(tmp_path, make_episodes):
    episodes = make_episodes((4, 3), with_actions=False)
    dataset = LeRobotDataset(write_dataset(tmp_path / "ds", episodes, fps=10, progress=False))
    assert not dataset.has_actions and "action" not in dataset.features and "action" not in dataset.stats
    assert dataset.episode(1).actions is None and dataset.episode(1).ee_pos is None
    assert np.array_equal(dataset.episode(1).frames, episodes[1].frames)
    with pytest.raises(DatasetError, match="action-free"):
        dataset.actions(0)


def test_data_files_roll_over_files_and_chunks(tmp_path, make_episodes):
    episodes = make_episodes((3, 4, 2, 5))
    root = write_dataset(tmp_path / "ds", episodes, fps=10, progress=False, data_file_size_mb=1e-6, chunks_size=2)
    files = sorted(str(p.relative_to(root)) for p in root.glob("data/*/*.parquet"))
    assert files == [
        "data/chunk-000/file-000.parquet",
        "data/chunk-000/file-001.parquet",
        "data/chunk-001/file-000.parquet",
        "data/chunk-001/file-001.parquet",
    ]
    dataset = LeRobotDataset(root)
    for i, expected in enumerate(episodes):
        assert np.array_equal(dataset.frames(i, np.arange(expected.length)), expected.frames)
        assert np.array_equal(dataset.actions(i), expected.actions)


def test_writer_rejects_mixed_splits_and_non_empty_root(tmp_path, make_episodes):
    mixed = make_episodes((3,)) + make_episodes((3,), with_actions=False)
    with pytest.raises(DatasetError, match=r"episodes\[1\]\.actions"):
        write_dataset(tmp_path / "mixed", mixed, fps=10, progress=False)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(DatasetError, match="not empty"):
        write_dataset(tmp_path / "full", make_episodes((3,)), fps=10, progress=False)


def _single_line(err: pytest.ExceptionInfo) -> str:
    message = str(err.value)
    assert "\n" not in message
    return message


def test_missing_and_empty_directories(tmp_path):
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(tmp_path / "nowhere")
    assert "nowhere" in _single_line(err) and "does not exist" in str(err.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(tmp_path / "empty")
    assert "meta/info.json: missing" in _single_line(err)


def test_empty_or_old_info_json(written):
    root, _ = written
    info_path = root / "meta/info.json"
    info = json.loads(info_path.read_text())
    info_path.write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    with pytest.raises(DatasetError, match="codebase_version is 'v2.1'"):
        LeRobotDataset(root)
    info_path.write_text(json.dumps({key: value for key, value in info.items() if key != "features"}))
    with pytest.raises(DatasetError, match=r"missing keys \['features'\]"):
        LeRobotDataset(root)
    info_path.write_text("")
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(root)
    assert "meta/info.json: empty" in _single_line(err)


def test_truncated_dataset(written):
    root, _ = written
    (root / "data/chunk-000/file-000.parquet").unlink()
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(root)
    assert "data/chunk-000/file-000.parquet: data file missing" in _single_line(err)


def test_data_file_short_of_rows(written):
    root, _ = written
    path = root / "data/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(path).slice(0, 14), path)
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(root)
    assert "episode 2 has 2 rows, expected 4" in _single_line(err)


def test_missing_column(written):
    root, _ = written
    path = root / "data/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(path).drop_columns(["action"]), path)
    with pytest.raises(DatasetError) as err:
        LeRobotDataset(root)
    assert "file-000.parquet: missing columns ['action']" in _single_line(err)

    episodes_path = root / "meta/episodes/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(episodes_path).drop_columns(["dataset_to_index"]), episodes_path)
    with pytest.raises(DatasetError, match=r"meta/episodes/chunk-000/file-000.parquet: missing columns \['dataset_to_index'\]"):
        LeRobotDataset(root)


def test_episode_count_must_match_info(written):
    root, _ = written
    episodes_path = root / "meta/episodes/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(episodes_path).slice(0, 2), episodes_path)
    with pytest.raises(DatasetError, match="total_episodes is 3, but meta/episodes lists 2"):
        LeRobotDataset(root)


def test_image_stats_are_per_channel_in_unit_range(tmp_path):
    frames = np.zeros((2, 2, 2, 3), np.uint8)
    frames[0, ..., 0] = 255  # red: half the pixels 0, half 255
    frames[..., 1] = 51  # green: constant 0.2
    frames[..., 2] = [[0, 102], [204, 255]]  # blue: 0, 0.4, 0.8, 1 in every frame
    episode = Episode(frames=frames, instruction="", task_index=0, suite="generic", task_name="generic")
    stats = LeRobotDataset(write_dataset(tmp_path / "ds", [episode], fps=5, progress=False)).stats["observation.image"]
    assert stats["mean"].shape == (3, 1, 1)
    assert np.allclose(stats["mean"].ravel(), [0.5, 0.2, 0.55]) and np.allclose(stats["std"].ravel()[:2], [0.5, 0.0])
    assert np.allclose(stats["std"].ravel()[2], np.std([0, 0.4, 0.8, 1.0]))
    assert np.allclose(stats["min"].ravel(), [0, 0.2, 0]) and np.allclose(stats["max"].ravel(), [1, 0.2, 1])
    assert stats["count"].tolist() == [2]


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # the factory is stateless
@given(
    lengths=st.lists(st.integers(1, 6), min_size=1, max_size=4),
    size=st.tuples(st.integers(1, 9), st.integers(1, 9)),
    action_dim=st.integers(2, 4),
    file_size_mb=st.sampled_from([1e-6, 100.0]),
)
def test_round_trip_for_any_shape_and_file_split(make_episodes, lengths, size, action_dim, file_size_mb):
    episodes = make_episodes(lengths, height=size[0], width=size[1], action_dim=action_dim)
    with tempfile.TemporaryDirectory() as tmp:
        root = write_dataset(Path(tmp) / "ds", episodes, fps=7, progress=False, data_file_size_mb=file_size_mb, chunks_size=2)
        dataset = LeRobotDataset(root)
        for i, expected in enumerate(episodes):
            got = dataset.episode(i)
            assert np.array_equal(got.frames, expected.frames) and np.array_equal(got.actions, expected.actions)
