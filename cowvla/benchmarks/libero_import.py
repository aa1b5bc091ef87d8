"""LIBERO's demo files (robomimic-style HDF5) -> our LeRobot v3.0 layout: ``cowvla data import libero``.

One file per task, as LIBERO ships them::

    data                        attrs: problem_info (JSON with language_instruction), bddl_file_name, env_args
    data/demo_<k>/actions       (T, 7) float: delta position, delta rotation, gripper (-1 open, +1 close)
    data/demo_<k>/obs/agentview_rgb, obs/eye_in_hand_rgb   (T, H, W, 3) uint8, upside down
    data/demo_<k>/obs/ee_pos (T, 3), obs/gripper_states (T, 2), obs/joint_states (T, 7)
    data/demo_<k>/dones         (T,)

Each demo becomes an episode: both views turned upright (`libero_format.upright`, the
evaluator's function), the file's own language instruction as the task, the 7-D actions
as they are, ``observation.state`` = end-effector position + gripper state. Demos are read in
numeric order whatever gaps their numbering has; ``drop_noops`` removes the steps that neither
move the arm nor change the gripper command (the filter of the widely used regenerated LIBERO
datasets). Several files (a suite, or all four) make one dataset, one task per instruction.
The dataset is built in a temporary folder beside the output and renamed into place at the end.
"""

from __future__ import annotations

import json
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from tqdm import tqdm

from cowvla.benchmarks.base import TrainingData
from cowvla.benchmarks.libero_format import ACTION_DIM, FPS, STATE_NAMES, resize, suite_of, upright
from cowvla.data.episode import Episode
from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.envs.tabletop import generic_videos

NOOP_THRESHOLD = 1e-4  # |arm action| below this, with the gripper command unchanged, is a no-op
ROBOT_TYPE = "libero_panda"
VIEW_KEYS = {"agentview": "obs/agentview_rgb", "wrist": "obs/eye_in_hand_rgb"}
_DEMO = re.compile(r"demo_(\d+)$")
_SCENE_PREFIX = re.compile(r"^(?:[A-Z]+_)*SCENE\d+_")  # libero_10/90 file names start KITCHEN_SCENE3_...


@dataclass
class ImportReport:
    """What an import read and wrote."""

    files: int = 0
    demos: int = 0
    frames: int = 0
    noops_dropped: int = 0
    tasks: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # e.g. an instruction that disagrees with its file name


def is_noop(actions: np.ndarray) -> np.ndarray:
    """``(T,)`` bool: step t neither moves (|a[:6]| < 1e-4) nor changes the gripper command from step t-1."""
    still = np.linalg.norm(actions[:, :-1], axis=1) < NOOP_THRESHOLD
    same_grip = np.concatenate([[True], actions[1:, -1] == actions[:-1, -1]])
    return still & same_grip


def _attr_json(path: Path, group: h5py.Group, key: str) -> Any:
    if key not in group.attrs:
        raise DatasetError(f"{path}: data attribute '{key}' missing; expected LIBERO's JSON {key}")
    value = group.attrs[key]
    try:
        return json.loads(value.decode() if isinstance(value, bytes) else str(value))
    except json.JSONDecodeError as err:
        raise DatasetError(f"{path}: data attribute '{key}' is not JSON ({err.msg}); expected LIBERO's JSON {key}") from None


def _name_instruction(path: Path) -> str:
    """The instruction a LIBERO file name spells: ``put_the_bowl_on_the_plate_demo.hdf5`` -> words."""
    stem = path.stem.removesuffix("_demo")
    return _SCENE_PREFIX.sub("", stem).replace("_", " ").strip()


@dataclass
class _File:
    """One opened-and-checked LIBERO file: its instruction, suite, task name and demo keys in order."""

    path: Path
    instruction: str
    suite: str
    task_name: str
    demos: list[str]


def _open(path: Path) -> h5py.File:
    if not path.is_file():
        raise DatasetError(f"{path}: file does not exist; expected a LIBERO demo file (*.hdf5)")
    try:
        return h5py.File(path, "r")
    except OSError:
        raise DatasetError(f"{path}: not an HDF5 file; expected a LIBERO demo file (robomimic-style HDF5)") from None


def _describe(path: Path, report: ImportReport) -> _File:
    with _open(path) as f:
        if "data" not in f:
            raise DatasetError(f"{path}: group 'data' missing; expected LIBERO's data/demo_* groups")
        data = f["data"]
        problem = _attr_json(path, data, "problem_info")
        instruction = problem.get("language_instruction") if isinstance(problem, dict) else None
        if not isinstance(instruction, str) or not instruction.strip():
            raise DatasetError(f"{path}: data attribute 'problem_info' has no 'language_instruction'; expected the task's instruction")
        instruction = " ".join(instruction.split())
        bddl = data.attrs.get("bddl_file_name")
        if bddl is None:
            raise DatasetError(f"{path}: data attribute 'bddl_file_name' missing; expected the task's BDDL file path")
        bddl = Path(bddl.decode() if isinstance(bddl, bytes) else str(bddl))
        demos = sorted((k for k in data.keys() if _DEMO.match(k)), key=lambda k: int(_DEMO.match(k).group(1)))
        if not demos:
            raise DatasetError(f"{path}: no data/demo_<k> groups; expected LIBERO's demos")
        for demo in demos:
            _check_demo(f, path, demo)
    named = _name_instruction(path)
    if named.lower() != instruction.lower().rstrip("."):
        report.notes.append(f"{path.name}: its language instruction {instruction!r} differs from its file name "
                            f"({named!r}); using the file's language")
    return _File(path, instruction, suite_of(bddl.parent.name), bddl.stem, demos)


# key -> expected shape (None: any size), after "data/<demo>/"
DEMO_SHAPES = {"actions": (None, ACTION_DIM), VIEW_KEYS["agentview"]: (None, None, None, 3),
               VIEW_KEYS["wrist"]: (None, None, None, 3), "obs/ee_pos": (None, 3), "obs/gripper_states": (None, 2),
               "obs/joint_states": (None, None), "dones": (None,)}


def _check_demo(h5: h5py.File, path: Path, demo: str) -> None:
    """Every key of a demo present, of its shape, one row per action; from the metadata, no data read."""
    steps = None
    for key, shape in DEMO_SHAPES.items():
        name = f"data/{demo}/{key}"
        if not isinstance(h5.get(name), h5py.Dataset):
            raise DatasetError(f"{path}: {name} missing; expected it in every LIBERO demo")
        got = h5[name].shape
        if len(got) != len(shape) or any(s is not None and s != g for s, g in zip(shape, got)):
            raise DatasetError(f"{path}: {name} has shape {got}; expected {shape} (None: any size)")
        if key in VIEW_KEYS.values() and h5[name].dtype != np.uint8:
            raise DatasetError(f"{path}: {name} has dtype {h5[name].dtype}; expected uint8 RGB frames")
        steps = got[0] if steps is None else steps
        if got[0] != steps:
            raise DatasetError(f"{path}: {name} has {got[0]} steps but data/{demo}/actions has {steps}; expected one per action")


def _episode(h5: h5py.File, file: _File, demo: str, task_index: int, drop_noops: bool) -> tuple[Episode, int]:
    g = h5[f"data/{demo}"]
    actions = g["actions"][()].astype(np.float32)
    keep = ~is_noop(actions) if drop_noops else np.ones(len(actions), dtype=bool)
    if not keep.any():
        raise DatasetError(f"{file.path}: data/{demo}/actions are all no-ops; expected a demo that moves")
    state = np.concatenate([g["obs/ee_pos"][()], g["obs/gripper_states"][()]], axis=1).astype(np.float32)[keep]
    episode = Episode(frames=upright(g[VIEW_KEYS["agentview"]][()][keep]), instruction=file.instruction,
                      task_index=task_index, suite=file.suite, task_name=file.task_name, actions=actions[keep],
                      ee_pos=state, success=True, seed=int(_DEMO.match(demo).group(1)),
                      views={"wrist": upright(g[VIEW_KEYS["wrist"]][()][keep])})
    return episode, int(len(actions) - keep.sum())


def expand_paths(paths: list[str | Path]) -> list[Path]:
    """Files as given; a folder stands for its ``*.hdf5`` files, sorted."""
    out: list[Path] = []
    for given in map(Path, paths):
        if given.is_dir():
            found = sorted(given.glob("*.hdf5"))
            if not found:
                raise DatasetError(f"{given}: folder holds no *.hdf5 files; expected LIBERO demo files")
            out.extend(found)
        else:
            out.append(given)
    return out


def import_libero(paths: list[str | Path], out: str | Path, drop_noops: bool = False, progress: bool = True) -> ImportReport:
    """Convert LIBERO demo files into one LeRobot v3.0 dataset at ``out`` (absent or empty).

    Parameters:
        paths: LIBERO ``*.hdf5`` files, or folders of them.
        out: the dataset directory to create.
        drop_noops: drop steps that neither move the arm nor change the gripper command.
        progress: show a progress bar over demos.
    """
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise DatasetError(f"{out}: already exists and is not an empty directory; expected a new dataset directory")
    report = ImportReport()
    files = [_describe(path, report) for path in expand_paths(paths)]
    task_of: dict[str, int] = {}
    for file in files:
        task_of.setdefault(file.instruction, len(task_of))
    episodes: list[Episode] = []
    with tqdm(total=sum(len(f.demos) for f in files), desc="import libero demos", disable=not progress) as bar:
        for file in files:
            with _open(file.path) as h5:
                for demo in file.demos:
                    episode, dropped = _episode(h5, file, demo, task_of[file.instruction], drop_noops)
                    if episodes and episode.frames.shape[1:] != episodes[0].frames.shape[1:]:
                        size, first = "x".join(map(str, episode.frames.shape[1:3])), "x".join(map(str, episodes[0].frames.shape[1:3]))
                        raise DatasetError(f"{file.path}: data/{demo}/{VIEW_KEYS['agentview']} has frames of {size}; "
                                           f"expected {first} like the files before it (one dataset, one frame size)")
                    episodes.append(episode)
                    report.noops_dropped += dropped
                    bar.update()
    out.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        write_dataset(work / "dataset", episodes, fps=FPS, robot_type=ROBOT_TYPE, progress=progress, state_names=STATE_NAMES)
        if out.exists():
            out.rmdir()
        (work / "dataset").rename(out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    report.files, report.demos, report.frames = len(files), len(episodes), sum(e.length for e in episodes)
    report.tasks = list(task_of)
    return report


def imported_splits(source: str | Path, bench: Any, views: tuple[str, ...], progress: bool = True) -> TrainingData:
    """The data stage's splits from an imported dataset: ``demos`` (the first
    ``benchmark.demos_per_task`` demos of every task of ``benchmark.suites``, frames resized to
    ``benchmark.image_size``), ``video`` (the same episodes without actions) and ``generic``
    (non-robot moving shapes, for the extractor's adaptation study)."""
    dataset = LeRobotDataset(source)
    missing = sorted(set(views[1:]) - set(dataset.view_names))
    if missing:
        raise DatasetError(f"{dataset.root}: no camera view(s) {missing}; expected the views benchmark.views names "
                           f"({list(views)}); the dataset has {['main', *dataset.view_names]}")
    per_task: dict[int, int] = {}
    demos, seen = [], set()
    for e in tqdm(range(dataset.num_episodes), desc="read imported demos", disable=not progress, leave=False):
        row = dataset.episode(e)
        seen.add(row.suite)
        if row.suite not in bench.suites or per_task.get(row.task_index, 0) >= bench.demos_per_task:
            continue
        per_task[row.task_index] = per_task.get(row.task_index, 0) + 1
        row.frames = resize(row.frames, bench.image_size)
        row.views = {name: resize(row.views[name], bench.image_size) for name in views[1:]}
        demos.append(row)
    if not demos:
        raise DatasetError(f"{dataset.root}: no episode of suites {list(bench.suites)}; expected some "
                           f"(the dataset's suites: {sorted(seen)})")
    video = [Episode(e.frames, e.instruction, e.task_index, e.suite, e.task_name, views=e.views, seed=e.seed) for e in demos]
    generic = generic_videos(bench.generic_videos, bench.generic_frames, bench.image_size, seed=bench.seed)
    instructions = sorted({e.instruction for e in demos})
    return TrainingData({"video": video, "demos": demos, "generic": generic}, instructions, int(dataset.fps),
                        {"demos/tasks": len(per_task)}, robot_type=ROBOT_TYPE)
