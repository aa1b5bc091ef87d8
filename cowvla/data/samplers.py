"""Index-addressable views of a `LeRobotDataset` for the model stages.

- `ClipSampler`: every window of ``clip_len`` frames at a temporal stride. It feeds the latent
  motion extractor (clips ``V_1:f``) and pre-training ``[T, v1, Q, vf]`` (paper §3.3), whose
  frames are `Clip.first_frame` and `Clip.last_frame`; a two-frame clip with ``frame_gap=0.6``
  is LAPA's frame pair.
- `KeyframeSampler`: co-fine-tuning windows ``[T, ṽ1, Q, A1, ṽ2, A2, …, A_N]`` (paper §3.4).
- `action_chunks`: every action chunk, to fit the FAST tokenizer.

Samplers hold only ``(episode, start)`` pairs; frames are decoded in ``__getitem__``, and
``window(i)`` gives the frame positions without decoding (for token caches).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset


@dataclass
class Clip:
    """``clip_len`` frames of one episode.

    Parameters:
        frames: ``(clip_len, H, W, 3)`` uint8.
        frame_indices: ``(clip_len,)`` positions of the frames in the episode.
        episode_index: the episode.
        start: position of the first frame.
        instruction: the episode's instruction.
        task_index: the benchmark task id of the episode.
    """

    frames: np.ndarray
    frame_indices: np.ndarray
    episode_index: int
    start: int
    instruction: str
    task_index: int

    @property
    def first_frame(self) -> np.ndarray:
        """``(H, W, 3)``: pre-training's ``v1``."""
        return self.frames[0]

    @property
    def last_frame(self) -> np.ndarray:
        """``(H, W, 3)``: pre-training's ``vf``."""
        return self.frames[-1]


@dataclass
class KeyframeWindow:
    """One co-fine-tuning window: ``N`` keyframes, each followed by its ``l_a``-step action chunk.

    Parameters:
        keyframes: ``(N, H, W, 3)`` uint8; keyframe ``j`` is frame ``start + j * l_a``.
        actions: ``(N, l_a, A)`` float32; chunk ``j`` is ``actions[start + j*l_a : start + (j+1)*l_a]``.
        action_is_pad: ``(N, l_a)`` bool, True where a step lies past the episode end and repeats
            the last action.
        frame_indices: ``(N,)`` episode positions of the keyframes (always real frames).
        clip_frames: ``(N * l_a,)`` episode positions of the clip ``V_1:f`` whose latent motion is the
            target (clamped to the last frame).
        episode_index: the episode.
        start: position of the first keyframe.
        instruction: the episode's instruction.
        task_index: the benchmark task id of the episode.
    """

    keyframes: np.ndarray
    actions: np.ndarray
    action_is_pad: np.ndarray
    frame_indices: np.ndarray
    clip_frames: np.ndarray
    episode_index: int
    start: int
    instruction: str
    task_index: int


def _windows(lengths: np.ndarray, last_start: np.ndarray, window_stride: int) -> np.ndarray:
    """``(num, 2)`` int64 ``(episode, start)`` for starts ``0, window_stride, …, last_start`` of each episode."""
    pairs = [(e, s) for e, stop in enumerate(last_start) for s in range(0, int(stop) + 1, window_stride)]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def _check_positive(owner: str, **values: int) -> None:
    for name, value in values.items():
        if value < 1:
            raise DatasetError(f"{owner}.{name}: expected a positive integer, got {value}")


class ClipSampler:
    """Every window of ``clip_len`` frames ``start, start + stride, …`` that fits in an episode.

    Parameters:
        dataset: the dataset.
        clip_len: frames per clip.
        stride: frames between consecutive clip frames.
        frame_gap: seconds between consecutive clip frames, converted with the dataset's fps
            (``stride = round(frame_gap * fps)``); replaces ``stride``, so give one of the two.
        window_stride: frames between the starts of consecutive windows.
    """

    def __init__(
        self,
        dataset: LeRobotDataset,
        clip_len: int = 16,
        stride: int = 1,
        frame_gap: float | None = None,
        window_stride: int = 1,
    ) -> None:
        if frame_gap is not None:
            if stride != 1:
                raise DatasetError(f"ClipSampler.frame_gap: give frame_gap or stride, not both (stride={stride}, frame_gap={frame_gap})")
            if frame_gap <= 0:
                raise DatasetError(f"ClipSampler.frame_gap: expected a positive number of seconds, got {frame_gap}")
            stride = max(1, round(frame_gap * dataset.fps))
        _check_positive("ClipSampler", clip_len=clip_len, stride=stride, window_stride=window_stride)
        self.dataset = dataset
        self.clip_len = clip_len
        self.stride = stride
        self.span = (clip_len - 1) * stride + 1  # frames from the first to the last clip frame
        lengths = dataset.episode_lengths
        if self.span > lengths.max():
            raise DatasetError(
                f"{dataset.root}: a clip of {clip_len} frames at stride {stride} spans {self.span} frames, "
                f"longer than every episode (longest {lengths.max()})"
            )
        self.windows = _windows(lengths, lengths - self.span, window_stride)

    def __len__(self) -> int:
        return len(self.windows)

    def window(self, i: int) -> tuple[int, np.ndarray]:
        """``(episode_index, frame_indices (clip_len,))`` of window ``i``, without decoding."""
        if not 0 <= i < len(self):
            raise IndexError(f"clip index {i} out of range [0, {len(self)})")
        episode, start = self.windows[i]
        return int(episode), start + self.stride * np.arange(self.clip_len)

    def __getitem__(self, i: int) -> Clip:
        episode, indices = self.window(i)
        return Clip(
            frames=self.dataset.frames(episode, indices),
            frame_indices=indices,
            episode_index=episode,
            start=int(indices[0]),
            instruction=self.dataset.instructions[episode],
            task_index=int(self.dataset.task_indices[episode]),
        )


class KeyframeSampler:
    """Co-fine-tuning windows of ``n_keyframes`` keyframes every ``chunk_len`` steps (paper §3.4).

    From a start ``t`` the keyframes are frames ``t, t + l_a, …, t + (N-1) l_a`` and chunk ``A_j``
    holds the ``l_a`` actions taken from keyframe ``j`` on, so each chunk follows its keyframe.
    With ``pad_end`` (the default) a window may run past the episode end as long as its *last*
    keyframe is a real frame; the missing steps of the last chunk repeat the last action (the
    stop action of a recorded demo) and are flagged in ``action_is_pad``. The rule follows
    inference: every decision after the first sits in the last keyframe's slot, so every state
    of an episode appears there, while windows whose later keyframes are copies of the final
    frame would teach that slot to stop (and stopping is absorbing: the next keyframe looks the
    same). With ``pad_end=False`` only windows wholly inside an episode are enumerated.

    Parameters:
        dataset: a dataset with actions.
        n_keyframes: ``N``.
        chunk_len: ``l_a``, actions per chunk and frames between keyframes.
        window_stride: frames between the starts of consecutive windows.
        pad_end: keep windows that run past the episode end, padded as described above.
    """

    def __init__(
        self,
        dataset: LeRobotDataset,
        n_keyframes: int = 2,
        chunk_len: int = 10,
        window_stride: int = 1,
        pad_end: bool = True,
    ) -> None:
        _check_positive("KeyframeSampler", n_keyframes=n_keyframes, chunk_len=chunk_len, window_stride=window_stride)
        if not dataset.has_actions:
            raise DatasetError(f"{dataset.root}: KeyframeSampler needs actions, but the dataset is action-free")
        self.dataset = dataset
        self.n_keyframes = n_keyframes
        self.chunk_len = chunk_len
        self.horizon = n_keyframes * chunk_len  # f, frames of the latent-motion clip V_1:f
        lengths = dataset.episode_lengths
        if self.horizon > lengths.max():
            raise DatasetError(
                f"{dataset.root}: {n_keyframes} keyframes x chunk_len {chunk_len} = {self.horizon} steps, "
                f"longer than every episode (longest {lengths.max()})"
            )
        last_start = lengths - 1 - (n_keyframes - 1) * chunk_len if pad_end else lengths - self.horizon
        self.windows = _windows(lengths, last_start, window_stride)

    def __len__(self) -> int:
        return len(self.windows)

    def __getitem__(self, i: int) -> KeyframeWindow:
        if not 0 <= i < len(self):
            raise IndexError(f"window index {i} out of range [0, {len(self)})")
        episode, start = (int(v) for v in self.windows[i])
        length = int(self.dataset.episode_lengths[episode])
        steps = start + np.arange(self.horizon)
        is_pad = steps >= length
        steps = np.minimum(steps, length - 1)
        actions = self.dataset.actions(episode)[steps]  # (N * l_a, A)
        keyframe_steps = steps[:: self.chunk_len]
        return KeyframeWindow(
            keyframes=self.dataset.frames(episode, keyframe_steps),
            actions=actions.reshape(self.n_keyframes, self.chunk_len, -1),
            action_is_pad=is_pad.reshape(self.n_keyframes, self.chunk_len),
            frame_indices=keyframe_steps,
            clip_frames=steps,
            episode_index=episode,
            start=start,
            instruction=self.dataset.instructions[episode],
            task_index=int(self.dataset.task_indices[episode]),
        )


def action_chunks(dataset: LeRobotDataset, chunk_len: int, stride: int = 1) -> np.ndarray:
    """``(num, chunk_len, A)`` float32: every complete chunk ``actions[t : t + chunk_len]``, ``t`` every ``stride`` steps.

    These are the chunks the FAST tokenizer is fitted on; chunks past an episode end are not padded.
    """
    _check_positive("action_chunks", chunk_len=chunk_len, stride=stride)
    if not dataset.has_actions:
        raise DatasetError(f"{dataset.root}: action_chunks needs actions, but the dataset is action-free")
    chunks = []
    for episode, length in enumerate(dataset.episode_lengths):
        if length >= chunk_len:
            windows = np.lib.stride_tricks.sliding_window_view(dataset.actions(episode), chunk_len, axis=0)
            chunks.append(windows[::stride].transpose(0, 2, 1))  # (n, A, l_a) -> (n, l_a, A)
    if not chunks:
        raise DatasetError(f"{dataset.root}: chunk_len {chunk_len} is longer than every episode (longest {dataset.episode_lengths.max()})")
    return np.concatenate(chunks).astype(np.float32)
