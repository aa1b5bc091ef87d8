"""Episodes stored in the LeRobotDataset v3.0 layout: `write_dataset` and the `LeRobotDataset` reader.

On-disk layout (conventions of lerobot 0.4, ``lerobot/datasets/utils.py``)::

    meta/info.json                                codebase_version "v3.0", fps, features, templates, totals
    meta/tasks.parquet                            index "task" (instruction string) -> column task_index
    meta/episodes/chunk-000/file-000.parquet      one row per episode (see EPISODE_COLUMNS)
    meta/stats.json                               per-feature statistics (`cowvla.data.stats`)
    data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet   frames, one row group per episode

Frames are the image feature ``observation.image``: PNG bytes in a ``struct<bytes, path>`` column,
as LeRobot embeds image features, so they round-trip bit-exactly; further camera views
(`Episode.views`) are image features ``observation.images.<name>`` stored the same way. ``action`` (absent for
action-free video: a dataset is all-actions or no-actions), ``observation.state`` (the
end-effector position) and ``observation.environment_state`` (the simulator's privileged state,
when recorded) are fixed-size float32 lists. Data files roll over to the next file
once they pass ``data_file_size_mb``, and to the next chunk every ``chunks_size`` files.

Choices where LeRobot leaves room, or where we add to it:

- ``task_index`` in the data is LeRobot's: the row of ``meta/tasks.parquet`` (LeRobot reads it
  with ``iloc``), one row per distinct instruction. The benchmark's own task id
  (`Episode.task_index`) is the episode column ``benchmark_task_index``; with our benchmark, whose
  task ids are 0..n-1 with one instruction each, both agree.
- Episode extras: ``suite``, ``task_name``, ``success``, ``seed``, ``benchmark_task_index``.
  LeRobot's per-episode ``stats/*`` columns are not written (its loader drops them).
- Every feature carries ``fps``, as LeRobot's v2.1 -> v3.0 converter writes.

The reader also opens datasets written by LeRobot itself, including video-backed ones (image
feature of dtype ``video``, frames decoded from ``videos/{key}/chunk-XXX/file-YYY.mp4``), and
takes the first listed task as the instruction of an episode that lists several.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from cowvla.data.episode import Episode
from cowvla.data.errors import DatasetError
from cowvla.data.stats import ImageStats, numeric_stats
from cowvla.data.video import decode_frames

CODEBASE_VERSION = "v3.0"
INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
EPISODES_DIR = "meta/episodes"
EPISODES_PATH = EPISODES_DIR + "/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
DEFAULT_CHUNKS_SIZE = 1000  # files per chunk directory
DEFAULT_DATA_FILE_SIZE_IN_MB = 100
DEFAULT_VIDEO_FILE_SIZE_IN_MB = 500

IMAGE_KEY = "observation.image"
VIEW_PREFIX = "observation.images."  # + a view name: further camera views (LeRobot's multi-camera naming)
ACTION_KEY = "action"
STATE_KEY = "observation.state"
ENV_STATE_KEY = "observation.environment_state"
DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
INFO_KEYS = ("codebase_version", "fps", "features", "data_path", "total_episodes", "total_frames")
EPISODE_COLUMNS = (
    "episode_index",
    "tasks",
    "length",
    "dataset_from_index",
    "dataset_to_index",
    "data/chunk_index",
    "data/file_index",
)
VIDEO_COLUMNS = ("chunk_index", "file_index", "from_timestamp", "to_timestamp")


def write_dataset(
    root: str | Path,
    episodes: list[Episode],
    fps: int,
    robot_type: str = "cowvla_tabletop",
    progress: bool = True,
    state_names: list[str] | None = None,
    data_file_size_mb: float = DEFAULT_DATA_FILE_SIZE_IN_MB,
    chunks_size: int = DEFAULT_CHUNKS_SIZE,
) -> Path:
    """Write ``episodes`` as a LeRobot v3.0 dataset at ``root`` (absent or empty) and return the path.

    Parameters:
        root: dataset directory; must not exist yet or be empty.
        episodes: the episodes, stored in order as episode 0, 1, ...; all share one frame size,
            and either all or none carry actions (and likewise ee_pos and env_state).
        fps: frames per second; ``timestamp = frame_index / fps``.
        robot_type: ``robot_type`` of ``meta/info.json``.
        progress: show a progress bar over episodes.
        state_names: names of the ``observation.state`` dimensions; None: ``ee_x, ee_y`` for the
            tabletop's 2-D end-effector position, unnamed otherwise.
        data_file_size_mb: a data file takes no further episode once it holds this many MB.
        chunks_size: data files per ``chunk-XXX`` directory.
    """
    root = Path(root)
    _check_episodes(episodes, fps)
    if root.exists() and any(root.iterdir()):
        raise DatasetError(f"{root}: directory is not empty, expected a new or empty dataset directory")
    tasks = _task_table(episodes)
    task_of = {task: i for i, task in enumerate(tasks)}
    features = _features(episodes[0], fps, state_names)
    schema = _data_schema(features)

    rows, image_stats = _write_data(root, episodes, fps, task_of, schema, progress, data_file_size_mb, chunks_size)
    episodes_path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    episodes_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(rows), episodes_path)
    pd.DataFrame({"task_index": np.arange(len(tasks), dtype=np.int64)}, index=pd.Index(tasks, name="task")).to_parquet(
        root / TASKS_PATH
    )
    _write_json(root / STATS_PATH, _dataset_stats(episodes, fps, task_of, image_stats))
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": len(episodes),
        "total_frames": sum(episode.length for episode in episodes),
        "total_tasks": len(tasks),
        "chunks_size": chunks_size,
        "data_files_size_in_mb": data_file_size_mb,
        "video_files_size_in_mb": DEFAULT_VIDEO_FILE_SIZE_IN_MB,
        "fps": fps,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": features,
    }
    _write_json(root / INFO_PATH, info)  # written last: its presence marks a complete dataset
    return root


def _check_episodes(episodes: list[Episode], fps: int) -> None:
    if not episodes:
        raise DatasetError("episodes: empty list, expected at least one Episode")
    if fps <= 0:
        raise DatasetError(f"fps: expected a positive integer, got {fps}")
    first = episodes[0]
    widths = {"actions": None if first.actions is None else first.actions.shape[-1],
              "ee_pos": None if first.ee_pos is None else first.ee_pos.shape[-1],
              "env_state": None if first.env_state is None else first.env_state.shape[-1]}
    for i, episode in enumerate(episodes):
        if episode.length == 0:
            raise DatasetError(f"episodes[{i}].frames: expected at least one frame")
        if episode.frames.shape[1:] != first.frames.shape[1:]:
            raise DatasetError(f"episodes[{i}].frames: expected frame shape {first.frames.shape[1:]}, got {episode.frames.shape[1:]}")
        if {k: v.shape[1:] for k, v in episode.views.items()} != {k: v.shape[1:] for k, v in first.views.items()}:
            raise DatasetError(f"episodes[{i}].views: expected the views and frame shapes of episodes[0], "
                               f"{ {k: v.shape[1:] for k, v in first.views.items()} }")
        for name, width in widths.items():
            value = getattr(episode, name)
            if (value is None) != (getattr(first, name) is None):
                raise DatasetError(f"episodes[{i}].{name}: expected {name} on all episodes or on none (episodes[0] differs)")
            if value is None:
                continue
            if value.ndim != 2 or value.shape[1] != width:
                raise DatasetError(f"episodes[{i}].{name}: expected shape (T, {width}), got {value.shape}")
            if not np.isfinite(value).all():
                raise DatasetError(f"episodes[{i}].{name}: expected finite values")


def _task_table(episodes: list[Episode]) -> list[str]:
    """Distinct instructions ordered by the smallest benchmark task id that uses them."""
    first_id: dict[str, int] = {}
    for episode in episodes:
        first_id[episode.instruction] = min(first_id.get(episode.instruction, episode.task_index), episode.task_index)
    return sorted(first_id, key=lambda task: (first_id[task], task))


def _image_keys(episode: Episode) -> dict[str, np.ndarray]:
    """Image feature key -> that view's frames, the main view first."""
    return {IMAGE_KEY: episode.frames, **{VIEW_PREFIX + name: frames for name, frames in episode.views.items()}}


def _features(episode: Episode, fps: int, state_names: list[str] | None) -> dict:
    features = {key: {"dtype": "image", "shape": list(frames.shape[1:]), "names": ["height", "width", "channels"]}
                for key, frames in _image_keys(episode).items()}
    if episode.ee_pos is not None:
        dim = episode.ee_pos.shape[1]
        if state_names is None:
            state_names = ["ee_x", "ee_y"] if dim == 2 else None
        elif len(state_names) != dim:
            raise DatasetError(f"state_names: {len(state_names)} names for a {dim}-dimensional observation.state")
        features[STATE_KEY] = {"dtype": "float32", "shape": [dim], "names": state_names}
    if episode.env_state is not None:
        dim = episode.env_state.shape[1]
        features[ENV_STATE_KEY] = {"dtype": "float32", "shape": [dim], "names": None}
    if episode.actions is not None:
        dim = episode.actions.shape[1]
        features[ACTION_KEY] = {"dtype": "float32", "shape": [dim], "names": [f"action_{i}" for i in range(dim)]}
    features.update(json.loads(json.dumps(DEFAULT_FEATURES)))
    for feature in features.values():
        feature["fps"] = fps
    return features


def _data_schema(features: dict) -> pa.Schema:
    fields = []
    for key, feature in features.items():
        if feature["dtype"] == "image":
            fields.append(pa.field(key, pa.struct([("bytes", pa.binary()), ("path", pa.string())])))
        elif key in DEFAULT_FEATURES:
            fields.append(pa.field(key, pa.from_numpy_dtype(np.dtype(feature["dtype"]))))
        else:
            fields.append(pa.field(key, pa.list_(pa.float32(), feature["shape"][0])))
    return pa.schema(fields)


def _write_data(
    root: Path,
    episodes: list[Episode],
    fps: int,
    task_of: dict[str, int],
    schema: pa.Schema,
    progress: bool,
    data_file_size_mb: float,
    chunks_size: int,
) -> tuple[list[dict], dict[str, ImageStats]]:
    """Write the data files, one row group per episode; return the episode rows and image statistics."""
    rows, image_stats = [], {key: ImageStats() for key in _image_keys(episodes[0])}
    chunk_index = file_index = 0
    writer, file_bytes, from_index = None, 0, 0
    try:
        for episode_index, episode in enumerate(tqdm(episodes, desc="write episodes", disable=not progress)):
            if writer is not None and file_bytes >= data_file_size_mb * 2**20:
                writer.close()
                writer = None
                chunk_index, file_index = _next_file(chunk_index, file_index, chunks_size)
            if writer is None:
                path = root / DATA_PATH.format(chunk_index=chunk_index, file_index=file_index)
                path.parent.mkdir(parents=True, exist_ok=True)
                writer, file_bytes = pq.ParquetWriter(path, schema), 0
            table = _episode_table(episode, episode_index, from_index, task_of[episode.instruction], fps, schema)
            writer.write_table(table)
            file_bytes += table.nbytes
            for key, frames in _image_keys(episode).items():
                image_stats[key].update(frames)
            rows.append(_episode_row(episode, episode_index, from_index, chunk_index, file_index))
            from_index += episode.length
    finally:
        if writer is not None:
            writer.close()
    return rows, image_stats


def _encode_png(frame: np.ndarray) -> bytes:
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(frame[..., ::-1]))  # OpenCV wants BGR
    if not ok:
        raise DatasetError(f"frame of shape {frame.shape}: PNG encoding failed")
    return buffer.tobytes()


def _episode_table(
    episode: Episode, episode_index: int, from_index: int, task_index: int, fps: int, schema: pa.Schema
) -> pa.Table:
    n = episode.length
    frame_index = np.arange(n, dtype=np.int64)
    columns = {
        key: pa.StructArray.from_arrays(
            [pa.array([_encode_png(f) for f in frames], pa.binary()), pa.nulls(n, pa.string())], names=["bytes", "path"],
        )
        for key, frames in _image_keys(episode).items()
    }
    columns |= {
        "timestamp": pa.array((frame_index / fps).astype(np.float32)),
        "frame_index": pa.array(frame_index),
        "episode_index": pa.array(np.full(n, episode_index, dtype=np.int64)),
        "index": pa.array(from_index + frame_index),
        "task_index": pa.array(np.full(n, task_index, dtype=np.int64)),
    }
    for key, value in ((ACTION_KEY, episode.actions), (STATE_KEY, episode.ee_pos), (ENV_STATE_KEY, episode.env_state)):
        if value is not None:
            flat = pa.array(np.asarray(value, dtype=np.float32).ravel())
            columns[key] = pa.FixedSizeListArray.from_arrays(flat, value.shape[1])
    return pa.table([columns[name] for name in schema.names], schema=schema)


def _episode_row(episode: Episode, episode_index: int, from_index: int, chunk_index: int, file_index: int) -> dict:
    return {
        "episode_index": episode_index,
        "tasks": [episode.instruction],
        "length": episode.length,
        "dataset_from_index": from_index,
        "dataset_to_index": from_index + episode.length,
        "data/chunk_index": chunk_index,
        "data/file_index": file_index,
        "meta/episodes/chunk_index": 0,
        "meta/episodes/file_index": 0,
        "suite": episode.suite,
        "task_name": episode.task_name,
        "success": bool(episode.success),
        "seed": int(episode.seed),
        "benchmark_task_index": int(episode.task_index),
    }


def _next_file(chunk_index: int, file_index: int, chunks_size: int) -> tuple[int, int]:
    """LeRobot's ``update_chunk_file_indices``."""
    if file_index == chunks_size - 1:
        return chunk_index + 1, 0
    return chunk_index, file_index + 1


def _dataset_stats(episodes: list[Episode], fps: int, task_of: dict[str, int], image_stats: dict[str, ImageStats]) -> dict:
    frame_index = np.concatenate([np.arange(e.length) for e in episodes])
    columns = {
        "timestamp": frame_index / fps,
        "frame_index": frame_index,
        "episode_index": np.concatenate([np.full(e.length, i) for i, e in enumerate(episodes)]),
        "index": np.arange(len(frame_index)),
        "task_index": np.concatenate([np.full(e.length, task_of[e.instruction]) for e in episodes]),
    }
    stats = {key: stats.result() for key, stats in image_stats.items()}
    for key, name in ((ACTION_KEY, "actions"), (STATE_KEY, "ee_pos"), (ENV_STATE_KEY, "env_state")):
        if getattr(episodes[0], name) is not None:
            stats[key] = numeric_stats(np.concatenate([getattr(e, name).astype(np.float32) for e in episodes]))
    stats.update({key: numeric_stats(values[:, None]) for key, values in columns.items()})
    return {key: {name: value.tolist() for name, value in feature.items()} for key, feature in stats.items()}


def _write_json(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=4, ensure_ascii=False))


@dataclass(frozen=True)
class _Location:
    """Where one episode's rows live: a data file, its row-group starts, and the episode's first row."""

    path: Path
    row_group_starts: np.ndarray  # (num_row_groups + 1,) cumulative row counts
    start: int


class LeRobotDataset:
    """Read-only view of a LeRobot v3.0 dataset; ``len`` is the number of frames.

    Opening validates the layout (info, tasks, episode table, every referenced data and video
    file, required columns, row counts) and raises `DatasetError` naming what is wrong.
    Frames are decoded on request only; actions and states are read once, without images.

    Parameters:
        root: dataset directory.
        image_key: the image or video feature to read as frames; by default ``observation.image``
            if present, else the first image/video feature of ``meta/info.json``.
    """

    def __init__(self, root: str | Path, image_key: str | None = None) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"{self.root}: dataset directory does not exist")
        self.info = _load_info(self.root)
        self.fps = float(self.info["fps"])
        self.features: dict = self.info["features"]
        self.image_key = _image_key(self.features, image_key, self.root / INFO_PATH)
        self.image_shape = tuple(self.features[self.image_key]["shape"])
        # further camera views: image features named observation.images.<name>, besides the main one
        self.view_names = [key[len(VIEW_PREFIX):] for key, feature in self.features.items()
                           if key.startswith(VIEW_PREFIX) and key != self.image_key and feature.get("dtype") == "image"]
        self.tasks = _load_tasks(self.root)
        self._episodes = _load_episodes(self.root, self._video_keys(), int(self.info["total_episodes"]))
        self.stats = _load_stats(self.root)
        self.episode_lengths = self._episodes["length"].to_numpy(dtype=np.int64)
        self.instructions = [str(tasks[0]) if len(tasks) else "" for tasks in self._episodes["tasks"]]
        self.task_indices = self._benchmark_task_indices()
        self._locations = self._locate_episodes()
        self._columns: dict[str, list[np.ndarray]] = {}

    @property
    def num_episodes(self) -> int:
        return len(self.episode_lengths)

    @property
    def has_actions(self) -> bool:
        return ACTION_KEY in self.features

    def __len__(self) -> int:
        return int(self.episode_lengths.sum())

    def episode(self, episode_index: int) -> Episode:
        """The whole episode, frames decoded."""
        self._check_episode_index(episode_index)
        row = self._episodes.iloc[episode_index]
        return Episode(
            frames=self.frames(episode_index, np.arange(self.episode_lengths[episode_index])),
            instruction=self.instructions[episode_index],
            task_index=int(self.task_indices[episode_index]),
            suite=str(row.get("suite", "")),
            task_name=str(row.get("task_name", "")),
            actions=self.actions(episode_index).copy() if self.has_actions else None,
            ee_pos=self.state(episode_index).copy() if STATE_KEY in self.features else None,
            env_state=self.environment_state(episode_index).copy() if ENV_STATE_KEY in self.features else None,
            success=bool(row.get("success", False)),
            seed=int(row.get("seed", 0)),
            views={name: self.frames(episode_index, np.arange(self.episode_lengths[episode_index]), view=name)
                   for name in self.view_names},
        )

    def seeds_by_task(self) -> dict[int, list[int]]:
        """Benchmark task index -> the initial-state seeds of its episodes, in episode order."""
        if "seed" not in self._episodes:
            raise DatasetError(f"{self.root / EPISODES_DIR}: no 'seed' column; expected one to replay initial states")
        out: dict[int, list[int]] = {}
        for task, seed in zip(self.task_indices.tolist(), self._episodes["seed"].tolist()):
            out.setdefault(task, []).append(int(seed))
        return out

    def frames(self, episode_index: int, indices: np.ndarray | list[int], view: str | None = None) -> np.ndarray:
        """Frames ``(k, H, W, 3)`` uint8 at positions ``indices`` (any order, repeats allowed) of an episode.

        Only the row groups holding those frames are read and only the requested frames decoded.
        ``view`` names one of `view_names` (a further camera); None reads the main image.
        """
        if view is not None and view not in self.view_names:
            raise DatasetError(f"{self.root / INFO_PATH}: no camera view {view!r}; expected one of {self.view_names}")
        self._check_episode_index(episode_index)
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        length = self.episode_lengths[episode_index]
        if len(indices) == 0 or indices.min() < 0 or indices.max() >= length:
            raise IndexError(f"episode {episode_index}: frame indices must be non-empty and in [0, {length}), got {indices.tolist()}")
        if view is not None:
            return self._image_frames(episode_index, indices, VIEW_PREFIX + view)
        if self.features[self.image_key]["dtype"] == "video":
            return self._video_frames(episode_index, indices)
        return self._image_frames(episode_index, indices, self.image_key)

    def actions(self, episode_index: int) -> np.ndarray:
        """``(T, A)`` float32 actions of an episode (read-only, cached)."""
        if not self.has_actions:
            raise DatasetError(f"{self.root / INFO_PATH}: features has no '{ACTION_KEY}' (action-free dataset)")
        self._check_episode_index(episode_index)
        return self._column(ACTION_KEY)[episode_index]

    def state(self, episode_index: int) -> np.ndarray:
        """``(T, D)`` float32 ``observation.state`` (end-effector position) of an episode (read-only, cached)."""
        if STATE_KEY not in self.features:
            raise DatasetError(f"{self.root / INFO_PATH}: features has no '{STATE_KEY}'")
        self._check_episode_index(episode_index)
        return self._column(STATE_KEY)[episode_index]

    def environment_state(self, episode_index: int) -> np.ndarray:
        """``(T, D)`` float32 ``observation.environment_state`` (privileged state) of an episode (read-only, cached)."""
        if ENV_STATE_KEY not in self.features:
            raise DatasetError(f"{self.root / INFO_PATH}: features has no '{ENV_STATE_KEY}'")
        self._check_episode_index(episode_index)
        return self._column(ENV_STATE_KEY)[episode_index]

    def _check_episode_index(self, episode_index: int) -> None:
        if not 0 <= episode_index < self.num_episodes:
            raise IndexError(f"episode index {episode_index} out of range [0, {self.num_episodes})")

    def _video_keys(self) -> list[str]:
        return [key for key, feature in self.features.items() if feature["dtype"] == "video"]

    def _benchmark_task_indices(self) -> np.ndarray:
        if "benchmark_task_index" in self._episodes:
            return self._episodes["benchmark_task_index"].to_numpy(dtype=np.int64)
        task_of = {task: i for i, task in enumerate(self.tasks)}
        return np.array([task_of.get(task, -1) for task in self.instructions], dtype=np.int64)

    def _locate_episodes(self) -> list[_Location]:
        required = [key for key, feature in self.features.items() if feature["dtype"] != "video"]
        locations: list[_Location | None] = [None] * self.num_episodes
        files = self._episodes.groupby(["data/chunk_index", "data/file_index"], sort=True)
        for (chunk_index, file_index), group in files:
            path = self.root / self.info["data_path"].format(chunk_index=int(chunk_index), file_index=int(file_index))
            episode_of_row = _read_data_column(path, required)
            parquet = pq.ParquetFile(path)
            sizes = [parquet.metadata.row_group(i).num_rows for i in range(parquet.metadata.num_row_groups)]
            starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            for episode_index, length in zip(group["episode_index"], group["length"]):
                rows = np.flatnonzero(episode_of_row == episode_index)
                if len(rows) != length or (len(rows) and rows[-1] - rows[0] + 1 != length):
                    raise DatasetError(
                        f"{path}: episode {episode_index} has {len(rows)} rows, expected {length} contiguous rows as meta/episodes lists"
                    )
                locations[int(episode_index)] = _Location(path, starts, int(rows[0]))
        for key in self._video_keys():
            for chunk_index, file_index in self._episodes[[f"videos/{key}/chunk_index", f"videos/{key}/file_index"]].drop_duplicates().itertuples(index=False):
                path = self._video_path(key, chunk_index, file_index)
                if not path.is_file():
                    raise DatasetError(f"{path}: video file missing, expected it for feature '{key}' as meta/episodes lists")
        return locations

    def _video_path(self, key: str, chunk_index: int, file_index: int) -> Path:
        template = self.info.get("video_path") or VIDEO_PATH
        return self.root / template.format(video_key=key, chunk_index=int(chunk_index), file_index=int(file_index))

    def _image_frames(self, episode_index: int, indices: np.ndarray, key: str) -> np.ndarray:
        location, shape = self._locations[episode_index], tuple(self.features[key]["shape"])
        rows = location.start + indices
        starts = location.row_group_starts
        first, last = np.searchsorted(starts, [rows.min(), rows.max()], side="right") - 1
        table = pq.ParquetFile(location.path).read_row_groups(range(first, last + 1), columns=[key])
        encoded = table.column(key).combine_chunks().field("bytes").take(pa.array(rows - starts[first]))
        out = np.empty((len(rows), *shape), dtype=np.uint8)
        for i, (row, data) in enumerate(zip(rows, encoded.to_pylist())):
            if data is None:
                raise DatasetError(f"{location.path}: '{key}' row {row} has no embedded image bytes")
            image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
            if image is None or image.shape != shape:
                shape = None if image is None else image.shape
                raise DatasetError(f"{location.path}: '{key}' row {row} decodes to {shape}, expected {shape}")
            out[i] = image[..., ::-1]  # OpenCV decodes to BGR
        return out

    def _video_frames(self, episode_index: int, indices: np.ndarray) -> np.ndarray:
        row = self._episodes.iloc[episode_index]
        prefix = f"videos/{self.image_key}"
        path = self._video_path(self.image_key, row[f"{prefix}/chunk_index"], row[f"{prefix}/file_index"])
        return decode_frames(path, float(row[f"{prefix}/from_timestamp"]) + indices / self.fps, self.fps)

    def _column(self, key: str) -> list[np.ndarray]:
        """Per-episode arrays of a numeric feature, read from every data file at the first request."""
        if key not in self._columns:
            dim = int(np.prod(self.features[key]["shape"]))
            tables: dict[Path, np.ndarray] = {}
            arrays = []
            for location, length in zip(self._locations, self.episode_lengths):
                if location.path not in tables:
                    column = pq.read_table(location.path, columns=[key]).column(key).combine_chunks()
                    tables[location.path] = np.asarray(column.flatten(), dtype=np.float32).reshape(-1, dim)
                array = tables[location.path][location.start : location.start + length].copy()
                array.setflags(write=False)
                arrays.append(array)
            self._columns[key] = arrays
        return self._columns[key]


def _load_json(path: Path, expected: str) -> dict:
    if not path.is_file():
        raise DatasetError(f"{path}: missing, expected {expected}")
    text = path.read_text()
    if not text.strip():
        raise DatasetError(f"{path}: empty, expected {expected}")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise DatasetError(f"{path}: invalid JSON ({err.msg} at line {err.lineno}), expected {expected}") from err
    if not isinstance(data, dict):
        raise DatasetError(f"{path}: expected {expected}, got a JSON {type(data).__name__}")
    return data


def _load_info(root: Path) -> dict:
    path = root / INFO_PATH
    info = _load_json(path, f"a JSON object with keys {', '.join(INFO_KEYS)}")
    missing = [key for key in INFO_KEYS if key not in info]
    if missing:
        raise DatasetError(f"{path}: missing keys {missing}, expected {list(INFO_KEYS)}")
    if not str(info["codebase_version"]).startswith("v3."):
        raise DatasetError(f"{path}: codebase_version is {info['codebase_version']!r}, expected 'v3.x' (LeRobotDataset v3 layout)")
    return info


def _image_key(features: dict, image_key: str | None, info_path: Path) -> str:
    visual = [key for key, feature in features.items() if feature.get("dtype") in ("image", "video")]
    if image_key is None:
        image_key = IMAGE_KEY if IMAGE_KEY in visual else (visual[0] if visual else None)
    if image_key not in visual:
        raise DatasetError(f"{info_path}: features has no image/video feature {image_key!r}, expected one of {visual}")
    return image_key


def _read_parquet(path: Path, expected: str) -> pd.DataFrame:
    """A whole parquet table; a DatasetError naming the file when it is truncated or not parquet."""
    try:
        return pd.read_parquet(path)
    except (pa.ArrowInvalid, OSError) as err:
        raise DatasetError(f"{path}: not a readable parquet file ({str(err).splitlines()[0]}), expected {expected}") from None


def _load_tasks(root: Path) -> list[str]:
    path = root / TASKS_PATH
    if not path.is_file():
        raise DatasetError(f"{path}: missing, expected a parquet table of task strings and task_index")
    table = _read_parquet(path, "a parquet table of task strings and task_index")
    if "task" in table.columns:
        table = table.set_index("task")
    if "task_index" not in table.columns:
        raise DatasetError(f"{path}: missing column 'task_index', expected index 'task' and column 'task_index'")
    table = table.sort_values("task_index")
    if not np.array_equal(table["task_index"].to_numpy(), np.arange(len(table))):
        raise DatasetError(f"{path}: task_index is {table['task_index'].tolist()}, expected 0..{len(table) - 1}")
    return [str(task) for task in table.index]


def _load_episodes(root: Path, video_keys: list[str], total_episodes: int) -> pd.DataFrame:
    paths = sorted((root / EPISODES_DIR).glob("chunk-*/file-*.parquet"))
    if not paths:
        raise DatasetError(f"{root / EPISODES_DIR}: no episode files, expected {EPISODES_PATH.format(chunk_index=0, file_index=0)}")
    required = list(EPISODE_COLUMNS) + [f"videos/{key}/{column}" for key in video_keys for column in VIDEO_COLUMNS]
    tables = []
    for path in paths:
        table = _read_parquet(path, "a parquet table of episodes")
        missing = [column for column in required if column not in table.columns]
        if missing:
            raise DatasetError(f"{path}: missing columns {missing}, expected {required}")
        tables.append(table)
    episodes = pd.concat(tables, ignore_index=True).sort_values("episode_index", ignore_index=True)
    if not np.array_equal(episodes["episode_index"].to_numpy(), np.arange(len(episodes))):
        raise DatasetError(f"{root / EPISODES_DIR}: episode_index values are not 0..{len(episodes) - 1}")
    if len(episodes) != total_episodes:
        raise DatasetError(f"{root / INFO_PATH}: total_episodes is {total_episodes}, but meta/episodes lists {len(episodes)}")
    return episodes


def _load_stats(root: Path) -> dict[str, dict[str, np.ndarray]]:
    stats = _load_json(root / STATS_PATH, "a JSON object of per-feature statistics")
    return {key: {name: np.asarray(value) for name, value in feature.items()} for key, feature in stats.items()}


def _read_data_column(path: Path, required: list[str]) -> np.ndarray:
    """The ``episode_index`` column of a data file, after checking the file holds every required column."""
    if not path.is_file():
        raise DatasetError(f"{path}: data file missing, expected it as meta/episodes lists (truncated dataset?)")
    try:
        names = pq.read_schema(path).names
    except pa.ArrowInvalid as err:
        raise DatasetError(f"{path}: not a readable parquet file ({err})") from err
    missing = [column for column in required if column not in names]
    if missing:
        raise DatasetError(f"{path}: missing columns {missing}, expected every non-video feature of meta/info.json")
    return pq.read_table(path, columns=["episode_index"]).column("episode_index").to_numpy()
