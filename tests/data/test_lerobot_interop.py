"""Our LeRobot v3.0 reader and writer against LeRobot's own dataset class (lerobot 0.4.x).

Skipped here: the newest lerobot, 0.4.4 (the only line with the v3.0 layout we write), requires
torch<2.11 and wandb<0.25, while this project pins torch==2.13.0 and wandb==0.31.0, so pip would
replace both (and pull CUDA wheels) to install it. The test runs wherever `lerobot` imports.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cowvla.data.lerobot import LeRobotDataset, write_dataset
from tests.data.conftest import synthetic_episode

SKIP_REASON = ("lerobot 0.4.4 (newest) requires torch<2.11 and wandb<0.25; this project pins torch==2.13.0 "
               "and wandb==0.31.0, so lerobot does not install beside them")
lerobot_dataset = pytest.importorskip("lerobot.datasets.lerobot_dataset", reason=SKIP_REASON)


def test_a_dataset_written_by_lerobot_reads_back_equal_with_ours(tmp_path: Path):
    episodes = [synthetic_episode(i, 4 + i, height=8, width=8) for i in range(3)]
    features = {"observation.image": {"dtype": "image", "shape": (8, 8, 3), "names": ["height", "width", "channels"]},
                "action": {"dtype": "float32", "shape": (3,), "names": None}}
    theirs = lerobot_dataset.LeRobotDataset.create("cowvla/interop", fps=10, features=features, root=tmp_path / "theirs",
                                                   use_videos=False)
    for episode in episodes:
        for t in range(episode.length):
            theirs.add_frame({"observation.image": episode.frames[t], "action": episode.actions[t], "task": episode.instruction})
        theirs.save_episode()
    theirs.finalize()
    ours = LeRobotDataset(tmp_path / "theirs")
    assert ours.episode_lengths.tolist() == [e.length for e in episodes]
    for i, episode in enumerate(episodes):
        np.testing.assert_array_equal(ours.frames(i, np.arange(episode.length)), episode.frames)
        np.testing.assert_array_equal(ours.actions(i), episode.actions)
        assert ours.instructions[i] == episode.instruction


def test_lerobots_dataset_class_opens_one_of_ours(tmp_path: Path):
    episodes = [synthetic_episode(i, 5, height=8, width=8) for i in range(2)]
    write_dataset(tmp_path / "ours", episodes, fps=10, progress=False)
    theirs = lerobot_dataset.LeRobotDataset("cowvla/ours", root=tmp_path / "ours")
    assert theirs.num_episodes == 2 and theirs.num_frames == 10
    item = theirs[6]  # episode 1, frame 1
    np.testing.assert_allclose(item["action"].numpy(), episodes[1].actions[1])
    assert item["task"] == episodes[1].instruction
