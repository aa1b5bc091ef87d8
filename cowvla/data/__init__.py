"""Episodes, their storage in the LeRobotDataset v3.0 layout, and the windows the stages read them through."""

from cowvla.data.episode import Episode
from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.data.samplers import action_chunks, frame_rows, keyframe_windows, window_starts

__all__ = [
    "DatasetError",
    "Episode",
    "LeRobotDataset",
    "action_chunks",
    "frame_rows",
    "keyframe_windows",
    "window_starts",
    "write_dataset",
]
