"""The measuring pieces of `cowvla bench train`: FLOP count, matmul peak, memory, bare loop."""

import numpy as np
import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from cowvla.models.vla import VLADecoder
from cowvla.models.vla.config import loss_group_id
from cowvla.stages.vla_common import VLATraining
from cowvla.tokenizers.vocab import VocabLayout
from cowvla.training import throughput
from tests.presets import vla_config


def _decoder(**overrides) -> tuple[VLADecoder, VocabLayout]:
    layout = VocabLayout(text_size=20, visual_size=40, action_size=30, latent_action_size=0)
    torch.manual_seed(0)
    config = vla_config("smoke", visual_features="none", cell_embedding=False, latent_weight=0.0,
                        group_weights={"visual_future": 1.0}, **overrides)
    model = VLADecoder(config, layout)
    model.lm.set_attn_implementation("eager")  # attention as two matmuls torch's counter sees
    return model, layout


def _batch(layout: VocabLayout, rows: int, length: int, supervised: int) -> dict:
    """No padding; the last ``supervised`` positions of each row labelled (group visual_future)."""
    ids = torch.randint(layout.ranges["visual"].start, layout.ranges["visual"].stop, (rows, length))
    labels = torch.full_like(ids, -100)
    labels[:, -supervised:] = ids[:, -supervised:]
    groups = torch.zeros_like(ids)
    groups[:, -supervised:] = loss_group_id("visual_future")
    return {"input_ids": ids, "attention_mask": torch.ones_like(ids), "labels": labels, "loss_groups": groups}


def test_flop_count_from_shapes_matches_torch_counting_a_real_step():
    model, layout = _decoder()
    batch = _batch(layout, rows=3, length=24, supervised=10)
    with FlopCounterMode(display=False) as counter:
        model(batch).loss.backward()
    counted = counter.get_total_flops()
    assert throughput.decoder_flops(model, batch) == pytest.approx(counted, rel=0.02)


def test_flop_count_grows_with_real_tokens_not_padding():
    model, layout = _decoder()
    batch = _batch(layout, rows=2, length=20, supervised=5)
    padded = {k: torch.cat([v, torch.zeros_like(v[:, :10]) + (-100 if k == "labels" else 0)], 1) for k, v in batch.items()}
    assert throughput.decoder_flops(model, padded) == pytest.approx(throughput.decoder_flops(model, batch))
    assert throughput.real_tokens(padded) == (40, 60)


def test_matmul_peak_is_a_plausible_rate():
    peak = throughput.matmul_peak(torch.device("cpu"), size=256, repeats=3)
    assert peak["dtype"] == "float32"
    assert 1e8 < peak["flops_per_s"] < 1e13


def test_peak_memory_is_reset_between_measurements():
    memory = throughput.PeakMemory(torch.device("cpu"))
    memory.reset()
    big = np.ones(64 * 2**20 // 8)  # 64 MiB, touched
    first = memory.read() - memory.base
    del big
    memory.reset()
    second = memory.read() - memory.base
    assert first > 0.05 and second < first / 2


def test_bare_loop_trains_the_model():
    model, layout = _decoder()
    batch = _batch(layout, rows=4, length=16, supervised=8)
    training = VLATraining(model)
    before = training.training_losses(batch, 0)[0].item()
    seconds = throughput.bare_loop(training, [batch] * 6, lr=1e-2, weight_decay=0.0, grad_clip=1.0,
                                   device=torch.device("cpu"))
    assert len(seconds) == 6 and min(seconds) > 0
    assert training.training_losses(batch, 0)[0].item() < before
    assert throughput.median_after(seconds, 2) == pytest.approx(float(np.median(seconds[2:])))
