"""The closed-loop learning curve taken while co-fine-tuning."""

import numpy as np
import pandas as pd
import torch

from cowvla.evaluation import evaluate
from cowvla.models.vla import VLADecoder
from cowvla.models.vq.model import VisualTokenizer
from cowvla.policy.learning_curve import LearningCurve
from cowvla.policy.vla_policy import VLAPolicy
from tests.presets import vla_config, vq_config
from cowvla.tokenizers.fast import FastTokenizer
from cowvla.tokenizers.vocab import VocabLayout


def _curve(tmp_path, every=2):
    torch.manual_seed(0)
    visual = VisualTokenizer(vq_config("smoke"))
    chunks = np.random.default_rng(0).uniform(-1, 1, (64, 10, 3))
    fast = FastTokenizer.fit(chunks, vocab_size=300)
    layout = VocabLayout(text_size=16, visual_size=visual.config.codebook_size, action_size=fast.vocab_size)
    config = vla_config("smoke")
    config.image_tokens = visual.tokens_per_image
    policy = VLAPolicy(VLADecoder(config, layout), visual, fast, lambda instruction: [1, 2, 3], 2, 10, True)
    policy.decoder.train()  # as during fine-tuning
    return LearningCurve(policy, ["goal"], 1, 32, every, tmp_path / "learning_curve.csv")


def test_points_at_multiples_are_recorded_and_survive_a_resume(tmp_path):
    curve = _curve(tmp_path)
    curve(1)  # not a multiple of every: nothing
    assert not curve.path.exists()
    curve(2)
    assert curve.policy.decoder.training  # evaluation put it back in training mode
    resumed = _curve(tmp_path)  # a new process after a kill finds the earlier point on disk
    resumed(4)
    resumed(4)  # a repeated step replaces its row
    rows = pd.read_csv(tmp_path / "learning_curve.csv")
    assert rows.step.tolist() == [2, 4]
    assert (rows.n == 10).all() and (rows["success/goal"] == rows.success).all()  # one suite: its rate is the average
    assert (rows.ci_low <= rows.success).all() and (rows.success <= rows.ci_high).all()


def test_decode_stats_cover_every_batch_of_an_evaluation(tmp_path):
    """Every batch's chunks are counted, not just the last batch's: all environments of a batch
    decide together every l_a steps until its longest episode ends."""
    policy = _curve(tmp_path).policy
    result = evaluate(policy, "goal", episodes_per_task=1, image_size=32, batch_size=4, progress=False)
    steps = result.to_frame().steps.to_numpy()
    batches = [steps[i : i + 4] for i in range(0, len(steps), 4)]
    assert len(batches) == 3
    assert policy.decode_stats["chunks"] == sum(len(b) * int(np.ceil(b.max() / 10)) for b in batches)
