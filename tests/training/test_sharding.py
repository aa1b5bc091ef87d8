"""FSDP2 (``perf.shard=fsdp2``): what leaves the shards is whole, and when it is refused.

Fast tier: a one-rank gloo group in this process runs the same FSDP2 code paths as K ranks
(each parameter a DTensor sharded over the group); the 2-rank runs are the slow tier's
(`tests/training/test_distributed.py`).
"""

import copy

import pytest
import torch
import torch.distributed as dist
from safetensors.torch import load_file, load_model, save_file, save_model
from transformers import LlamaConfig, LlamaForCausalLM

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import run_pipeline
from cowvla.training import distributed, sharding
from cowvla.training.checkpoint import load_checkpoint, save_checkpoint
from tests.conftest import SMOKE


class _TiedLM(torch.nn.Module):
    """A two-layer Llama with tied embeddings, in the training loop's contract."""

    def __init__(self):
        super().__init__()
        self.lm = LlamaForCausalLM(LlamaConfig(vocab_size=40, hidden_size=16, num_hidden_layers=2, num_attention_heads=2,
                                               num_key_value_heads=1, intermediate_size=32, tie_word_embeddings=True))

    def training_losses(self, batch, step):
        return self.lm(input_ids=batch, labels=batch).loss, {}


@pytest.fixture
def one_rank():
    dist.init_process_group("gloo", store=dist.HashStore(), rank=0, world_size=1)
    yield
    dist.destroy_process_group()


def _sharded_step(model: torch.nn.Module, first_id: int = 0) -> torch.optim.Optimizer:
    sharding.shard(model)
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-2)
    model.training_losses(torch.arange(first_id, first_id + 12).reshape(2, 6), 0)[0].backward()
    optimizer.step()
    return optimizer


def test_a_sharded_model_saves_and_checkpoints_its_full_state(one_rank, tmp_path):
    torch.manual_seed(0)
    plain = _TiedLM()
    model = copy.deepcopy(plain)
    optimizer = _sharded_step(model)
    assert sharding.is_sharded(model) and not sharding.is_sharded(plain)

    # The saved weights: the names and shapes an unsharded model writes, tied weights once.
    save_model(plain, str(tmp_path / "plain.safetensors"))
    expected = {k: v.shape for k, v in load_file(tmp_path / "plain.safetensors").items()}
    full = sharding.full_state_dict(model)
    assert {k: v.shape for k, v in full.items()} == expected
    assert all(type(v) is torch.Tensor and v.device.type == "cpu" for v in full.values())
    save_file(full, str(tmp_path / "gathered.safetensors"))
    load_model(_TiedLM(), str(tmp_path / "gathered.safetensors"))  # strict: loads as an unsharded model's file

    # A checkpoint of the shards restores them into a freshly sharded copy: weights and AdamW moments.
    ckpt = tmp_path / "last.safetensors"
    save_checkpoint(ckpt, 1, {"model": sharding.FullModel(model)}, {"model": sharding.FullOptimizer(model, optimizer)}, {})
    other = copy.deepcopy(plain)
    other_optimizer = _sharded_step(other, first_id=20)  # another batch: other weights and moments until loaded
    assert any(not torch.equal(v, full[k]) for k, v in sharding.full_state_dict(other).items())
    assert load_checkpoint(ckpt, {"model": sharding.FullModel(other)},
                           {"model": sharding.FullOptimizer(other, other_optimizer)}, {}) == 1
    for k, v in sharding.full_state_dict(other).items():
        assert torch.equal(v, full[k]), k
    mine, theirs = (sharding.FullOptimizer(m, o).state_dict()["state"] for m, o in ((model, optimizer), (other, other_optimizer)))
    assert mine.keys() == theirs.keys()
    for name in mine:
        assert torch.equal(mine[name]["exp_avg"], theirs[name]["exp_avg"]), name


def test_fsdp2_with_the_learning_curve_is_refused_under_torchrun(monkeypatch, tmp_path):
    monkeypatch.setattr(distributed, "init", lambda device: distributed.World(rank=0, size=2))
    cfg = compose([*SMOKE, f"paths.root={tmp_path}", "perf.shard=fsdp2"])
    with pytest.raises(UserError, match="perf.shard=fsdp2 with finetune.curve_every>0"):
        run_pipeline(cfg, target="finetune", log=lambda line: None)
