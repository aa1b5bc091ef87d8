"""Clip, keyframe-window and action-chunk sampling over a written dataset.

The synthetic actions store their own time step in dim 0 and their episode in dim 1, so
every chunk can be checked against the step it must start at."""

from __future__ import annotations

import numpy as np
import pytest

from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.data.samplers import ClipSampler, KeyframeSampler, action_chunks

LENGTHS = (20, 12, 7)


@pytest.fixture
def dataset(tmp_path, make_episodes):
    episodes = make_episodes(LENGTHS)
    return LeRobotDataset(write_dataset(tmp_path / "ds", episodes, fps=10, progress=False)), episodes


def test_clip_sampler_enumerates_strided_windows(dataset):
    ds, episodes = dataset
    sampler = ClipSampler(ds, clip_len=4, stride=3)  # spans 10 frames
    assert len(sampler) == (20 - 10 + 1) + (12 - 10 + 1)  # episode 2 (7 frames) is too short
    assert sampler.windows[:, 0].tolist() == [0] * 11 + [1] * 3
    clip = sampler[12]  # episode 1, start 1
    assert (clip.episode_index, clip.start) == (1, 1)
    assert clip.frame_indices.tolist() == [1, 4, 7, 10]
    assert clip.frames.shape == (4, 6, 8, 3) and np.array_equal(clip.frames, episodes[1].frames[[1, 4, 7, 10]])
    assert np.array_equal(clip.first_frame, episodes[1].frames[1]) and np.array_equal(clip.last_frame, episodes[1].frames[10])
    assert (clip.instruction, clip.task_index) == (episodes[1].instruction, episodes[1].task_index)
    with pytest.raises(IndexError):
        sampler[len(sampler)]


def test_clip_sampler_window_stride_and_frame_gap(dataset):
    ds, _ = dataset
    sampler = ClipSampler(ds, clip_len=2, frame_gap=0.6, window_stride=5)  # 0.6 s at 10 fps = 6 frames
    assert sampler.stride == 6
    assert sampler.windows.tolist() == [[0, 0], [0, 5], [0, 10], [1, 0], [1, 5], [2, 0]]
    episode, indices = sampler.window(4)
    assert episode == 1 and indices.tolist() == [5, 11]
    with pytest.raises(DatasetError, match="not both"):
        ClipSampler(ds, clip_len=2, stride=2, frame_gap=0.6)


def test_clip_longer_than_every_episode(dataset):
    ds, _ = dataset
    with pytest.raises(DatasetError) as err:
        ClipSampler(ds, clip_len=11, stride=2)
    assert str(ds.root) in str(err.value) and "spans 21 frames, longer than every episode (longest 20)" in str(err.value)


def test_keyframe_window_pairs_each_keyframe_with_its_chunk(dataset):
    ds, episodes = dataset
    sampler = KeyframeSampler(ds, n_keyframes=3, chunk_len=4, pad_end=False)  # f = 12
    assert len(sampler) == (20 - 12 + 1) + (12 - 12 + 1)
    window = sampler[3]  # episode 0, start 3
    assert (window.episode_index, window.start) == (0, 3)
    assert window.keyframes.shape == (3, 6, 8, 3) and window.actions.shape == (3, 4, 3)
    assert window.frame_indices.tolist() == [3, 7, 11]
    assert np.array_equal(window.keyframes, episodes[0].frames[[3, 7, 11]])
    for j in range(3):
        assert window.actions[j, :, 0].tolist() == list(range(3 + 4 * j, 3 + 4 * (j + 1)))
        assert window.actions[j, 0, 0] == window.frame_indices[j]  # chunk j starts at keyframe j
    assert set(window.actions[..., 1].ravel()) == {0}
    assert window.clip_frames.tolist() == list(range(3, 15))
    assert not window.action_is_pad.any()
    assert sampler[len(sampler) - 1].episode_index == 1


def test_keyframe_windows_past_the_end_keep_their_last_keyframe_real(dataset):
    ds, episodes = dataset
    sampler = KeyframeSampler(ds, n_keyframes=2, chunk_len=5, window_stride=2)
    # The last keyframe (start + 5) must be a real frame: starts 0..14 of 20 frames, 0 of 7.
    assert sampler.windows[sampler.windows[:, 0] == 0, 1].tolist() == list(range(0, 15, 2))
    assert sampler.windows[sampler.windows[:, 0] == 2, 1].tolist() == [0]
    window = sampler[int(np.flatnonzero((sampler.windows == [0, 14]).all(axis=1))[0])]
    assert window.frame_indices.tolist() == [14, 19]
    assert window.actions[:, :, 0].tolist() == [[14, 15, 16, 17, 18], [19] * 5]
    assert window.action_is_pad.tolist() == [[False] * 5, [False, True, True, True, True]]
    assert (window.frame_indices < len(episodes[0].frames)).all()
    assert np.array_equal(window.keyframes, episodes[0].frames[[14, 19]])
    assert window.clip_frames.tolist() == list(range(14, 20)) + [19] * 4


def test_keyframe_sampler_errors(dataset, tmp_path, make_episodes):
    ds, _ = dataset
    with pytest.raises(DatasetError, match="= 21 steps, longer than every episode"):
        KeyframeSampler(ds, n_keyframes=3, chunk_len=7)
    video_only = LeRobotDataset(write_dataset(tmp_path / "video", make_episodes((12,), with_actions=False), fps=10, progress=False))
    with pytest.raises(DatasetError, match="action-free"):
        KeyframeSampler(video_only)
    with pytest.raises(DatasetError, match="KeyframeSampler.chunk_len"):
        KeyframeSampler(ds, chunk_len=0)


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
