"""Small files in LIBERO's own demo layout (robomimic-style HDF5), written with h5py for the tests."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np


def write_libero_file(path: Path, instruction: str, suite_folder: str = "libero_spatial", demos=(0, 1),
                      steps: int = 12, size: int = 32, seed: int = 0, noop_steps=(), name: str | None = None) -> Path:
    """A LIBERO task file with ``demos`` (their numbers; gaps allowed) of ``steps`` steps each.

    Frames are random (so a rotation shows); ``noop_steps`` of every demo get zero arm motion and
    the previous step's gripper command. The file is named after ``name`` (default: the instruction).
    """
    rng = np.random.default_rng(seed)
    stem = (name or instruction).replace(" ", "_")
    path = Path(path) / f"{stem}_demo.hdf5"
    path.parent.mkdir(parents=True, exist_ok=True)
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs["problem_info"] = json.dumps({"problem_name": "libero_tabletop_manipulation", "domain_name": "robosuite",
                                                 "language_instruction": instruction})
        data.attrs["bddl_file_name"] = f"chiliocosm/bddl_files/{suite_folder}/{stem}.bddl"
        data.attrs["env_args"] = json.dumps({"type": 1, "env_name": "Libero_Tabletop_Manipulation",
                                             "env_kwargs": {"camera_heights": size, "camera_widths": size}})
        for k in demos:
            demo = data.create_group(f"demo_{k}")
            actions = rng.uniform(-1, 1, (steps, 7)).astype(np.float64)
            actions[:, -1] = np.where(rng.random(steps) < 0.5, -1.0, 1.0)
            for t in noop_steps:
                actions[t, :-1] = 0.0
                actions[t, -1] = actions[t - 1, -1] if t > 0 else actions[t, -1]
            demo.create_dataset("actions", data=actions)
            demo.create_dataset("dones", data=np.eye(1, steps, steps - 1, dtype=np.uint8)[0])
            obs = demo.create_group("obs")
            for key in ("agentview_rgb", "eye_in_hand_rgb"):
                obs.create_dataset(key, data=rng.integers(0, 256, (steps, size, size, 3), dtype=np.uint8))
            obs.create_dataset("ee_pos", data=rng.normal(size=(steps, 3)))
            obs.create_dataset("gripper_states", data=rng.normal(size=(steps, 2)))
            obs.create_dataset("joint_states", data=rng.normal(size=(steps, 7)))
    return path
