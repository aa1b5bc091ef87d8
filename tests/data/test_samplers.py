"""Window starts, frame rows, co-fine-tuning windows and action chunks over a written dataset.

The synthetic actions store their own time step in dim 0 and their episode in dim 1, so
every chunk can be checked against the step it must start at."""

from __future__ import annotations

import numpy as np
import pytest

from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.data.samplers import action_chunks, frame_rows, keyframe_windows, window_starts

LENGTHS = (20, 12, 7)


@pytest.fixture
def dataset(tmp_path, make_episodes):
    episodes = make_episodes(LENGTHS)
    return LeRobotDataset(write_dataset(tmp_path / "ds", episodes, fps=10, progress=False)), episodes


def test_window_starts_step_by_stride_up_to_each_last_start():
    lengths = np.array(LENGTHS)
    starts = window_starts(lengths, lengths - 10, stride=5)  # windows of 10 frames wholly inside
    assert starts.tolist() == [[0, 0], [0, 5], [0, 10], [1, 0]]  # episode 2 (7 frames) is too short
    assert window_starts(lengths, lengths - 30).shape == (0, 2)


def test_frame_rows_are_flat_and_clamped_at_the_episode_end():
    lengths = np.array(LENGTHS)  # episodes start at flat rows 0, 20, 32
    rows = frame_rows(lengths, np.array([[0, 3], [1, 9], [2, 0]]), np.array([0, 2, 4]))
    assert rows.tolist() == [[3, 5, 7], [29, 31, 31], [32, 34, 36]]


def test_keyframe_windows_pair_each_keyframe_with_its_chunk(dataset):
    ds, episodes = dataset
    starts = keyframe_windows(ds, n_keyframes=3, chunk_len=4, pad_end=False)  # f = 12
    assert len(starts) == (20 - 12 + 1) + (12 - 12 + 1)
    assert starts[3].tolist() == [0, 3] and starts[-1].tolist() == [1, 0]
    keyframes = frame_rows(ds.episode_lengths, starts[3:4], np.arange(3) * 4)[0]
    assert keyframes.tolist() == [3, 7, 11]
    actions = np.concatenate([e.actions for e in episodes])
    chunks = actions[frame_rows(ds.episode_lengths, starts[3:4], np.arange(12))[0]].reshape(3, 4, -1)
    for j in range(3):
        assert chunks[j, :, 0].tolist() == list(range(3 + 4 * j, 3 + 4 * (j + 1)))
        assert chunks[j, 0, 0] == keyframes[j]  # chunk j starts at keyframe j


def test_keyframe_windows_past_the_end_keep_their_last_keyframe_real(dataset):
    ds, episodes = dataset
    starts = keyframe_windows(ds, n_keyframes=2, chunk_len=5, window_stride=2)
    # The last keyframe (start + 5) must be a real frame: starts 0..14 of 20 frames, 0 of 7.
    assert starts[starts[:, 0] == 0, 1].tolist() == list(range(0, 15, 2))
    assert starts[starts[:, 0] == 2, 1].tolist() == [0]
    last = starts[(starts == [0, 14]).all(axis=1)]
    assert frame_rows(ds.episode_lengths, last, np.array([0, 5]))[0].tolist() == [14, 19]
    clip = frame_rows(ds.episode_lengths, last, np.arange(10))[0]
    assert clip.tolist() == list(range(14, 20)) + [19] * 4  # the last chunk repeats the last step


def test_keyframe_windows_errors(dataset, tmp_path, make_episodes):
    ds, _ = dataset
    with pytest.raises(DatasetError, match="= 21 steps, longer than every episode"):
        keyframe_windows(ds, n_keyframes=3, chunk_len=7)
    video_only = LeRobotDataset(write_dataset(tmp_path / "video", make_episodes((12,), with_actions=False), fps=10, progress=False))
    with pytest.raises(DatasetError, match="action-free"):
        keyframe_windows(video_only)
    with pytest.raises(DatasetError, match="keyframe_windows.chunk_len"):
        keyframe_windows(ds, chunk_len=0)


def test_action_chunks(dataset):
    ds, episodes = dataset
    chunks = action_chunks(ds, chunk_len=8, stride=4)
    starts = [list(range(0, 20 - 8 + 1, 4)), list(range(0, 12 - 8 + 1, 4))]  # episode 2 is shorter than 8
    assert chunks.shape == (len(starts[0]) + len(starts[1]), 8, 3) and chunks.dtype == np.float32
    assert chunks[:, 0, 0].tolist() == starts[0] + starts[1]
    assert chunks[:, :, 1].tolist() == [[0] * 8] * len(starts[0]) + [[1] * 8] * len(starts[1])
    assert np.array_equal(chunks[3], episodes[0].actions[12:20])
    with pytest.raises(DatasetError, match="longer than every episode"):
        action_chunks(ds, chunk_len=21)
