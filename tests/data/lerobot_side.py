"""LeRobot's side of the interop test; runs in the `make lerobot-interop` environment (lerobot and
the torch it pins), never in the project's own, and imports nothing of cowvla.

    python lerobot_side.py read ROOT OUT.npz         every frame of the dataset at ROOT, as LeRobot loads it
    python lerobot_side.py write EPISODES.npz ROOT   the episodes in EPISODES.npz, written by LeRobot (images
                                                    in the data files) and, at ROOT-video, as mp4 video

``read`` saves each feature as one array over all frames (images ``(N, H, W, 3)`` uint8), with
the task strings and LeRobot's ``num_episodes`` and ``num_frames``. ``write`` takes arrays
``frames_<e>``, ``actions_<e>``, ``state_<e>`` and a ``tasks`` list.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

REPO_ID = "cowvla/interop"  # only names the dataset: `root` is read, nothing is downloaded


def read(root: Path, out: Path) -> None:
    dataset = LeRobotDataset(REPO_ID, root=root)
    camera_keys = set(dataset.meta.camera_keys)
    columns: dict[str, list] = {}
    for i in range(len(dataset)):
        for key, value in dataset[i].items():
            if key in camera_keys:  # LeRobot hands images over as float (C, H, W) in [0, 1]
                value = (value.permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
            elif hasattr(value, "numpy"):
                value = value.numpy()
            columns.setdefault(key, []).append(value)
    np.savez(out, num_episodes=dataset.num_episodes, num_frames=dataset.num_frames,
             **{key: np.stack(values) if key != "task" else np.array(values) for key, values in columns.items()})


def write(episodes_file: Path, root: Path) -> None:
    data = np.load(episodes_file)
    tasks = [str(t) for t in data["tasks"]]
    first = data["frames_0"]
    features = {
        "observation.image": {"dtype": "image", "shape": first.shape[1:], "names": ["height", "width", "channels"]},
        "observation.state": {"dtype": "float32", "shape": data["state_0"].shape[1:], "names": None},
        "action": {"dtype": "float32", "shape": data["actions_0"].shape[1:], "names": None},
    }
    for target, use_videos in ((root, False), (root.with_name(root.name + "-video"), True)):
        if use_videos:
            features["observation.image"]["dtype"] = "video"
        dataset = LeRobotDataset.create(REPO_ID, fps=10, features=features, root=target, use_videos=use_videos)
        for e, task in enumerate(tasks):
            for t in range(len(data[f"frames_{e}"])):
                dataset.add_frame({"observation.image": data[f"frames_{e}"][t], "observation.state": data[f"state_{e}"][t],
                                   "action": data[f"actions_{e}"][t], "task": task})
            dataset.save_episode()
        dataset.finalize()


if __name__ == "__main__":
    command, source, target = sys.argv[1:]
    {"read": read, "write": write}[command](Path(source), Path(target))
