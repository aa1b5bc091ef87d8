"""The displacement probe: near 1 on a linear signal, near 0 on noise, episodes kept apart, the
still-frame reference blind to motion, and the residual probes blind to what the scene predicts."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cowvla.metrics.motion_probe import demo_clip_starts, motion_probes, probe_r2, unpredicted_part
from cowvla.models.lme import LatentMotionExtractor
from tests.presets import lme_config


def test_probe_reads_a_linear_signal_and_not_noise():
    rng = np.random.default_rng(0)
    targets = rng.normal(size=(400, 2))
    signal = np.concatenate([targets @ rng.normal(size=(2, 32)), rng.normal(size=(400, 32))], axis=1)
    assert probe_r2(signal + 0.05 * rng.normal(size=signal.shape), targets) > 0.95
    assert probe_r2(rng.normal(size=(400, 64)), targets) < 0.1


def test_the_unpredicted_part_keeps_only_what_the_conditions_cannot_say():
    # The target is a linear function of the scene plus a part only the motion knows: after the
    # scene's prediction is taken out, the scene reads nothing of it and the motion reads it all.
    rng = np.random.default_rng(0)
    scene, motion_only = rng.normal(size=(400, 8)), rng.normal(size=(400, 2))
    targets = scene @ rng.normal(size=(8, 2)) + motion_only
    rest = unpredicted_part(scene, targets)
    assert probe_r2(scene, targets) > 0.5
    assert probe_r2(scene, rest) < 0.05
    assert probe_r2(np.concatenate([motion_only, rng.normal(size=(400, 8))], axis=1), rest) > 0.9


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


class _SameStartDemos:
    """Twelve 6-frame demos that open on one frame and then differ: a square moves by a
    demo-dependent step, and the state's first two entries follow it."""

    def __init__(self, size: int = 32, n: int = 12, length: int = 6):
        self.episode_lengths = np.full(n, length)
        rng = np.random.default_rng(1)
        self._frames, self._states = [], []
        for _ in range(n):
            step = rng.integers(-3, 4, size=2)
            frames = np.full((length, size, size, 3), 40, dtype=np.uint8)
            states = np.zeros((length, 4), dtype=np.float32)
            for t in range(length):
                y, x = 12 + step[0] * t // 2, 12 + step[1] * t // 2
                frames[t, y : y + 6, x : x + 6] = 220
                states[t, :2] = (x, y)
            self._frames.append(frames)
            self._states.append(states)

    def frames(self, episode: int, steps: np.ndarray) -> np.ndarray:
        return self._frames[episode][steps]

    def state(self, episode: int) -> np.ndarray:
        return self._states[episode]


def test_still_first_frame_probe_cannot_see_the_motion():
    # Every demo starts on the same frame, so z_s of the first frame held still is one vector for
    # all of them and predicts none of the displacement, whatever the extractor learned.
    torch.manual_seed(0)
    extractor = LatentMotionExtractor(lme_config("smoke")).eval()
    demos = _SameStartDemos(size=extractor.config.image_size)
    metrics = motion_probes(extractor, demos, np.arange(extractor.config.num_frames), n_clips=12)
    assert set(metrics) == {"probe_zm_r2", "probe_zs_r2", "probe_zs_still_r2", "probe_zm_residual_r2",
                            "probe_zs_residual_r2", "probe_clips"}
    assert metrics["probe_clips"] == 12
    assert metrics["probe_zs_still_r2"] <= 0.0
