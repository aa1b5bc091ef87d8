"""The displacement probe: near 1 on a linear signal, near 0 on noise, and episodes kept apart."""

from __future__ import annotations

import numpy as np
import pytest

from cowvla.metrics.motion_probe import demo_clip_starts, probe_r2


def test_probe_reads_a_linear_signal_and_not_noise():
    rng = np.random.default_rng(0)
    targets = rng.normal(size=(400, 2))
    signal = np.concatenate([targets @ rng.normal(size=(2, 32)), rng.normal(size=(400, 32))], axis=1)
    assert probe_r2(signal + 0.05 * rng.normal(size=signal.shape), targets) > 0.95
    assert probe_r2(rng.normal(size=(400, 64)), targets) < 0.1


def test_probe_needs_enough_rows():
    with pytest.raises(ValueError, match="at least 8 rows"):
        probe_r2(np.zeros((4, 3)), np.zeros((4, 2)))


class _Demos:
    episode_lengths = np.array([10, 30, 40, 16, 50])


def test_one_window_per_demo_long_enough_for_it():
    starts = demo_clip_starts(_Demos(), span=16, n=10, seed=0)
    assert sorted(starts[:, 0].tolist()) == [1, 2, 3, 4]  # demo 0 is shorter than a clip
    lengths = _Demos.episode_lengths[starts[:, 0]]
    assert np.all(starts[:, 1] >= 0) and np.all(starts[:, 1] + 16 <= lengths)
