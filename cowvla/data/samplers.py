"""Which (episode, t) windows a stage reads, and the frame rows each window covers.

- `window_starts`: ``(M, 2)`` (episode, t) for t = 0, stride, … up to a last start per episode.
- `frame_rows`: the flat frame rows of given steps after each (episode, t), clamped at the
  episode end (the last frame repeats). Every stage indexes frames, token caches and action
  caches through it.
- `keyframe_windows`: co-fine-tuning window starts ``[T, ṽ1, Q, A1, ṽ2, A2, …, A_N]`` (paper §3.4).
- `action_chunks`: every action chunk, to fit the FAST tokenizer.

Rows are flat over a split's frames, episode after episode (the dataset's own ``index`` order).
"""

from __future__ import annotations

import numpy as np

from cowvla.data.errors import DatasetError
from cowvla.data.lerobot import LeRobotDataset


def window_starts(lengths: np.ndarray, last_start: np.ndarray, stride: int = 1) -> np.ndarray:
    """``(M, 2)`` int64 (episode, t) for ``t = 0, stride, …, last_start[episode]`` of each episode."""
    pairs = [(e, s) for e, stop in enumerate(last_start) for s in range(0, int(stop) + 1, stride)]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def frame_rows(lengths: np.ndarray, starts: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """``(M, K)`` flat frame rows of ``steps (K,)`` after each ``starts (M, 2)`` (episode, t).

    Steps past an episode's end stay on its last frame.
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    episode, t = starts[:, 0], starts[:, 1]
    local = np.minimum(t[:, None] + np.asarray(steps, dtype=np.int64)[None], lengths[episode][:, None] - 1)
    return offsets[episode][:, None] + local


def _check_positive(owner: str, **values: int) -> None:
    for name, value in values.items():
        if value < 1:
            raise DatasetError(f"{owner}.{name}: expected a positive integer, got {value}")


def keyframe_windows(dataset: LeRobotDataset, n_keyframes: int = 2, chunk_len: int = 10, window_stride: int = 1,
                     pad_end: bool = True) -> np.ndarray:
    """``(M, 2)`` (episode, t) of co-fine-tuning windows: ``n_keyframes`` keyframes every ``chunk_len`` steps.

    From a start ``t`` the keyframes are frames ``t, t + l_a, …, t + (N-1) l_a`` and chunk ``A_j``
    holds the ``l_a`` actions taken from keyframe ``j`` on, so each chunk follows its keyframe.
    With ``pad_end`` (the default) a window may run past the episode end as long as its *last*
    keyframe is a real frame; the missing steps of the last chunk repeat the last action (the
    stop action of a recorded demo). The rule follows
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

    The keyframes of a window are its `frame_rows` at steps ``j · l_a``.
    """
    _check_positive("keyframe_windows", n_keyframes=n_keyframes, chunk_len=chunk_len, window_stride=window_stride)
    if not dataset.has_actions:
        raise DatasetError(f"{dataset.root}: keyframe_windows needs actions, but the dataset is action-free")
    horizon = n_keyframes * chunk_len  # f, frames of the latent-motion clip V_1:f
    lengths = dataset.episode_lengths
    if horizon > lengths.max():
        raise DatasetError(
            f"{dataset.root}: {n_keyframes} keyframes x chunk_len {chunk_len} = {horizon} steps, "
            f"longer than every episode (longest {lengths.max()})"
        )
    last_start = lengths - 1 - (n_keyframes - 1) * chunk_len if pad_end else lengths - horizon
    return window_starts(lengths, last_start, window_stride)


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
