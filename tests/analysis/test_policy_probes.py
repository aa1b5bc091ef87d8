import numpy as np
import pytest
import torch

from cowvla._analysis.policy_probes import TARGETS, ProbeStates, decision_states, fit_probes, one_hot, plot_probes
from cowvla.models.vla import VLADecoder
from cowvla.models.vq.model import VisualTokenizer
from cowvla.policy.vla_policy import VLAPolicy
from cowvla.tokenizers.fast import FastTokenizer
from cowvla.tokenizers.vocab import VocabLayout
from tests.presets import vla_config, vq_config


def _states(features: np.ndarray, targets: np.ndarray) -> ProbeStates:
    episode = np.repeat(np.arange(len(targets) // 4), 4)  # four states per episode
    return ProbeStates({"state": features}, targets, episode)


def test_probes_read_targets_that_are_linear_in_the_features_and_not_from_noise():
    rng = np.random.default_rng(0)
    targets = rng.uniform(0, 1, (240, 8))
    linear = targets @ rng.normal(size=(8, 32)) + 0.01 * rng.normal(size=(240, 32))
    table = fit_probes(_states(linear, targets))
    assert set(table["target"]) == set(TARGETS) and (table["r2"] > 0.95).all()
    assert (table["error"] < table["mean_error"]).all()
    noise = fit_probes(_states(rng.normal(size=(240, 32)), targets))
    assert (noise["r2"] < 0.2).all()
    # held-out states come from held-out episodes: one in three
    assert noise["n_test"].iloc[0] == 4 * len(range(0, 60, 3))


def test_probes_need_episodes_on_both_sides_and_plot_every_target(tmp_path):
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="cannot be split 1 in 3"):
        fit_probes(ProbeStates({"state": rng.normal(size=(4, 3))}, rng.normal(size=(4, 8)), np.zeros(4, int)))
    table = fit_probes(_states(rng.normal(size=(48, 5)), rng.normal(size=(48, 8))))
    files = plot_probes(table, tmp_path)
    assert files.png.stat().st_size > 0 and len(files.csv.read_text().splitlines()) == 1 + len(TARGETS)


def test_one_hot_marks_each_cell_code():
    out = one_hot(np.array([[2, 0], [1, 1]]), codebook_size=3)
    np.testing.assert_array_equal(out, [[0, 0, 1, 1, 0, 0], [0, 1, 0, 0, 1, 0]])



def test_decision_states_read_the_frames_through_the_visual_stem():
    """A decoder with a visual stem decides from its frames' pixels as well as their VQ codes;
    a probe of its decision state without them would probe a state no rollout reaches."""
    torch.manual_seed(0)
    visual = VisualTokenizer(vq_config("smoke"))
    fast = FastTokenizer.fit(np.random.default_rng(0).uniform(-1, 1, (64, 10, 3)), vocab_size=300)
    layout = VocabLayout(text_size=16, visual_size=visual.config.codebook_size, action_size=fast.vocab_size)
    config = vla_config("smoke")
    config.image_tokens = visual.tokens_per_image
    assert config.visual_features == "conv"
    policy = VLAPolicy(VLADecoder(config, layout), visual, fast, lambda instruction: [1, 2, 3], 2, 10, True)
    frames = np.random.default_rng(1).integers(0, 256, (2, 32, 32, 3), dtype=np.uint8)
    codes = policy.keyframe_ids(frames)
    states = decision_states(policy, codes, [[1, 2, 3]] * 2, frames)
    brighter = decision_states(policy, codes, [[1, 2, 3]] * 2, np.clip(frames.astype(int) + 60, 0, 255).astype(np.uint8))
    assert states.shape == (2, config.backbone.hidden_size)
    assert not np.allclose(states, brighter, atol=1e-4)  # same codes, other pixels: another state
