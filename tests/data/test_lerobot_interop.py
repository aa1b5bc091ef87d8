"""Our LeRobot v3.0 datasets against LeRobot's own `LeRobotDataset` (lerobot 0.4.4).

lerobot 0.4.4 pins torch<2.11 and wandb<0.25, so it cannot live beside this project's pins;
`make lerobot-interop` gives it an environment of its own (`.venv-lerobot`), and its side of each
test (`lerobot_side.py`) runs there as a subprocess. Our datasets (tabletop demos, a LIBERO import,
a Meta-World recording) must load in LeRobot with the frames, states, actions and task strings we
wrote; datasets LeRobot writes (images in the data files, or mp4 video) must load in ours.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cowvla.benchmarks.libero_import import import_libero
from cowvla.data.episode import Episode
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.envs.tabletop.collect import collect_episodes
from cowvla.envs.tabletop.tasks import suite_tasks
from tests.benchmarks.libero_files import write_libero_file
from tests.data.conftest import synthetic_episode

ROOT = Path(__file__).resolve().parents[2]
LEROBOT_PYTHON = ROOT / ".venv-lerobot" / "bin" / "python"
LEROBOT_SIDE = Path(__file__).with_name("lerobot_side.py")

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not LEROBOT_PYTHON.exists(), reason="LeRobot's environment is missing (make lerobot-interop)")]


def lerobot(command: str, source: Path, target: Path) -> None:
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"HF_HUB_OFFLINE": "1"}
    done = subprocess.run([str(LEROBOT_PYTHON), str(LEROBOT_SIDE), command, str(source), str(target)],
                          capture_output=True, text=True, timeout=600, env=environment)
    assert done.returncode == 0, done.stderr[-3000:]


def loaded_by_lerobot(root: Path, tmp_path: Path) -> dict[str, np.ndarray]:
    out = tmp_path / f"{root.name}-as-lerobot-loads-it.npz"
    lerobot("read", root, out)
    return dict(np.load(out))


def assert_lerobot_sees(episodes: list[Episode], theirs: dict[str, np.ndarray]) -> None:
    """LeRobot's frame-by-frame view of a dataset holds exactly these episodes."""
    lengths = [e.length for e in episodes]
    assert int(theirs["num_episodes"]) == len(episodes) and int(theirs["num_frames"]) == sum(lengths)
    np.testing.assert_array_equal(theirs["episode_index"], np.repeat(np.arange(len(episodes)), lengths))
    np.testing.assert_array_equal(theirs["frame_index"], np.concatenate([np.arange(n) for n in lengths]))
    np.testing.assert_array_equal(theirs["observation.image"], np.concatenate([e.frames for e in episodes]))
    for view in episodes[0].views:
        np.testing.assert_array_equal(theirs[f"observation.images.{view}"], np.concatenate([e.views[view] for e in episodes]))
    np.testing.assert_array_equal(theirs["action"], np.concatenate([e.actions for e in episodes]))
    np.testing.assert_array_equal(theirs["observation.state"], np.concatenate([e.ee_pos for e in episodes]))
    if episodes[0].env_state is not None:
        np.testing.assert_array_equal(theirs["observation.environment_state"], np.concatenate([e.env_state for e in episodes]))
    assert theirs["task"].tolist() == [e.instruction for e in episodes for _ in range(e.length)]


def test_lerobot_loads_our_tabletop_demos_as_we_wrote_them(tmp_path: Path):
    tasks = suite_tasks(["spatial", "object"], {"spatial": [0], "object": [1]})
    episodes = collect_episodes(tasks, 1, seed=3, image_size=32, progress=False)
    write_dataset(tmp_path / "tabletop", episodes, fps=10, progress=False)
    assert_lerobot_sees(episodes, loaded_by_lerobot(tmp_path / "tabletop", tmp_path))


def test_lerobot_loads_a_libero_import_with_both_cameras(tmp_path: Path):
    write_libero_file(tmp_path / "hdf5", "pick up the black bowl and place it on the plate", demos=(0, 3), steps=6, seed=1)
    write_libero_file(tmp_path / "hdf5", "put the cream cheese in the bowl", "libero_object", demos=(1,), steps=5, seed=2)
    import_libero([tmp_path / "hdf5"], tmp_path / "libero", progress=False)
    ours = LeRobotDataset(tmp_path / "libero")
    episodes = [ours.episode(i) for i in range(ours.num_episodes)]
    assert [len(e.views) for e in episodes] == [1, 1, 1]  # the wrist camera beside agentview
    assert_lerobot_sees(episodes, loaded_by_lerobot(tmp_path / "libero", tmp_path))


@pytest.mark.skipif(importlib.util.find_spec("metaworld") is None, reason="Meta-World is not installed (make metaworld-deps)")
def test_lerobot_loads_a_metaworld_recording(tmp_path: Path):
    from cowvla.benchmarks import get_benchmark
    from cowvla.benchmarks.metaworld_sim import RenderSettings, collect
    from cowvla.config.compose import compose

    bench = get_benchmark(compose(["benchmark=metaworld_mt10"]).benchmark)
    reach = bench.tasks(["mt10"], {"mt10": [0]})
    episodes = collect(bench, reach, 1, 10_000, 0.1, RenderSettings(32, ("corner4", "gripperPOV"), False, 0),
                       workers=1, labelled=True, progress=False)
    write_dataset(tmp_path / "metaworld", episodes, fps=80, robot_type="sawyer", progress=False)
    assert_lerobot_sees(episodes, loaded_by_lerobot(tmp_path / "metaworld", tmp_path))


def test_datasets_lerobot_writes_load_in_ours(tmp_path: Path):
    # 64 px: LeRobot's AV1 encoder (SVT-AV1) crashes on smaller frames.
    episodes = [synthetic_episode(i, 5 + i, height=64, width=64) for i in range(3)]
    arrays = {f"{name}_{e}": value for e, episode in enumerate(episodes)
              for name, value in (("frames", episode.frames), ("actions", episode.actions), ("state", episode.ee_pos))}
    np.savez(tmp_path / "episodes.npz", tasks=np.array([e.instruction for e in episodes]), **arrays)
    lerobot("write", tmp_path / "episodes.npz", tmp_path / "theirs")

    for root in (tmp_path / "theirs", tmp_path / "theirs-video"):
        ours = LeRobotDataset(root)
        assert ours.episode_lengths.tolist() == [e.length for e in episodes]
        assert ours.instructions == [e.instruction for e in episodes]
        for i, episode in enumerate(episodes):
            np.testing.assert_array_equal(ours.actions(i), episode.actions)
            np.testing.assert_array_equal(ours.state(i), episode.ee_pos)

    images = LeRobotDataset(tmp_path / "theirs")
    for i, episode in enumerate(episodes):
        np.testing.assert_array_equal(images.frames(i, np.arange(episode.length)), episode.frames)
    # AV1 is lossy: our decoder must give the frames LeRobot's own decoder gives.
    video = LeRobotDataset(tmp_path / "theirs-video")
    decoded = loaded_by_lerobot(tmp_path / "theirs-video", tmp_path)["observation.image"]
    ours = np.concatenate([video.frames(i, np.arange(e.length)) for i, e in enumerate(episodes)])
    np.testing.assert_array_equal(ours, decoded)
