"""VLADecoder: loss terms, motion-query isolation, presets, checkpoint loading, training."""

import dataclasses

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from transformers import LlamaConfig, LlamaForCausalLM

from cowvla.models.vla import (
    LOSS_GROUPS,
    BackboneConfig,
    VLAConfig,
    VLADecoder,
    build_finetune,
    build_multiframe_pretrain,
    build_pretrain,
    collate,
    paper_layout,
)
from tests.presets import vla_config

D = vla_config("smoke").latent_dim


def _finetune_batch(layout, seed=0, B=3):
    rng = np.random.default_rng(seed)
    seqs, targets = [], []
    for b in range(B):
        text = rng.integers(0, 20, size=2 + b)
        frames = [rng.integers(0, 40, size=4) for _ in range(2)]
        actions = [rng.integers(0, 30, size=3 + b), rng.integers(0, 30, size=2)]
        seqs.append(build_finetune(text, frames, actions, layout))
        targets.append(rng.standard_normal(D).astype(np.float32))
    return collate(seqs, layout, targets)


def _with_weights(model, group_weights, latent_weight):
    config = dataclasses.replace(model.config, group_weights=group_weights, latent_weight=latent_weight)
    torch.manual_seed(0)
    new = VLADecoder(config, model.layout).eval()
    new.load_state_dict(model.state_dict())
    return new


def test_loss_matches_manual_computation(model, layout):
    batch = _finetune_batch(layout)
    weights = {"action": 1.0, "visual_first": 0.3, "visual_future": 0.01}
    model = _with_weights(model, weights, latent_weight=0.1)
    out = model(batch, return_logits=True)
    assert out.logits.shape == (*batch["input_ids"].shape, layout.size)
    assert out.z_hat.shape == (3, D)

    logits, target, group = out.logits[:, :-1], batch["labels"][:, 1:], batch["loss_groups"][:, 1:]
    expected = 0.0
    for name, w in weights.items():
        sel = group == LOSS_GROUPS.index(name)
        ce = F.cross_entropy(logits[sel], target[sel])
        assert out.metrics[f"loss/{name}_ce"] == pytest.approx(ce.item(), rel=1e-5)
        expected += w * ce
    mse = (out.z_hat - batch["latent_target"]).pow(2).mean()
    assert out.metrics["loss/latent"] == pytest.approx(mse.item(), rel=1e-5)
    expected += 0.1 * mse
    assert out.loss.item() == pytest.approx(expected.item(), rel=1e-5)

    sel = group == LOSS_GROUPS.index("action")
    masked = logits[sel].masked_fill(~model.action_mask, float("-inf"))
    correct = masked.argmax(-1) == target[sel]
    first = batch["input_ids"][:, :-1][sel] == layout.boa_id
    assert first.sum() == 6  # 2 chunks x 3 rows
    assert out.metrics["acc/action"] == pytest.approx(correct.float().mean().item())
    assert out.metrics["acc/action_first"] == pytest.approx(correct[first].float().mean().item())


def test_zero_weights_skip_terms(model, layout):
    batch = _finetune_batch(layout)
    only_action = _with_weights(model, {"action": 1.0, "visual_first": 0.0}, latent_weight=0.0)
    out = only_action(batch)
    assert out.z_hat is None
    assert set(out.metrics) == {"loss/action_ce", "acc/action", "acc/action_first", "loss/total"}
    assert out.loss.item() == pytest.approx(out.metrics["loss/action_ce"])
    out.loss.backward()
    assert all(p.grad is None for p in only_action.latent_head.parameters())

    nothing = _with_weights(model, {}, latent_weight=1.0)
    calls = []
    nothing.lm_head.register_forward_hook(lambda *args: calls.append(1))
    out = nothing(batch)
    assert calls == []  # no CE term active: the LM head is never applied
    assert set(out.metrics) == {"loss/latent", "loss/total"}
    assert out.loss.item() == pytest.approx(out.metrics["loss/latent"])


def _z_hat(model, layout, input_ids):
    ids = torch.as_tensor(input_ids).unsqueeze(0)  # (1, L)
    batch = {"input_ids": ids, "attention_mask": torch.ones_like(ids), "labels": torch.full_like(ids, -100),
             "loss_groups": torch.zeros_like(ids), "latent_target": torch.zeros(1, D),
             "latent_mask": torch.ones(1, dtype=torch.bool)}
    with torch.no_grad():
        return model(batch).z_hat[0]


def test_query_sees_only_its_past(model, layout):
    seq = build_finetune([1, 2, 3], [[0, 1, 2], [3, 4, 5]], [[6, 7], [8, 9]], layout)
    ids, q = seq.input_ids, seq.q_position
    z = _z_hat(model, layout, ids)
    replacement = int(layout.to_global("action", [29])[0])
    for pos in range(len(ids)):
        if pos == q:
            continue
        changed = ids.copy()
        changed[pos] = replacement
        z2 = _z_hat(model, layout, changed)
        if pos > q:
            torch.testing.assert_close(z2, z, rtol=0, atol=1e-6)
        else:
            assert not torch.allclose(z2, z, atol=1e-4), f"changing position {pos} < Q did not change z_hat"


def test_query_replaces_its_embedding_row(model, layout):
    ids = build_pretrain([1], [0, 1], [2, 3], layout).input_ids
    z = _z_hat(model, layout, ids)
    with torch.no_grad():
        model.lm.get_input_embeddings().weight[layout.motion_query_id] += 5.0
    torch.testing.assert_close(_z_hat(model, layout, ids), z)
    with torch.no_grad():
        model.motion_query += 1.0
    assert not torch.allclose(_z_hat(model, layout, ids), z, atol=1e-4)


def test_latent_batch_errors(model, layout):
    two_q = build_pretrain([0], [0], None, layout)
    ids = np.concatenate([two_q.input_ids, two_q.input_ids])
    two_q = dataclasses.replace(two_q, input_ids=ids, labels=np.concatenate([two_q.labels] * 2),
                                loss_groups=np.concatenate([two_q.loss_groups] * 2))
    with pytest.raises(ValueError, match="at most one motion query"):
        model(collate([two_q], layout, [np.zeros(D)]))
    no_q = build_multiframe_pretrain([0], [[0]], layout)
    with pytest.raises(ValueError, match="no motion query"):
        model(collate([no_q], layout, [np.zeros(D)]))
    with pytest.raises(KeyError, match="latent_target"):
        model(collate([build_pretrain([0], [0], None, layout)], layout))


def test_few_steps_reduce_loss(model, layout):
    batch = _finetune_batch(layout, B=4)
    model = _with_weights(model, {"action": 1.0, "visual_first": 0.1, "visual_future": 0.1}, 0.1).train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-2)
    losses = []
    for _ in range(25):
        out = model(batch)
        opt.zero_grad()
        out.loss.backward()
        opt.step()
        losses.append(out.loss.item())
    assert losses[-1] < 0.5 * losses[0]
    assert out.metrics["acc/action"] > 0.5


def test_paper_preset_on_meta_device():
    with torch.device("meta"):
        model = VLADecoder(vla_config("paper"), paper_layout())
    n = model.num_parameters()
    assert 8.3e9 < n < 8.7e9  # Emu3-8.5B-shaped
    assert all(p.is_meta for p in model.parameters())
    assert model.latent_head.net[-1].out_features == 1792


def test_cpu_preset_builds(layout):
    model = VLADecoder(vla_config("cpu"), layout)
    assert model.lm.config.hidden_size == 128 and model.lm.config.num_hidden_layers == 4


def test_qwen2_backbone(layout):
    config = vla_config("smoke")
    config.backbone = dataclasses.replace(config.backbone, arch="qwen2")
    model = VLADecoder(config, layout)
    assert model.lm.config.model_type == "qwen2"
    out = model(_finetune_batch(layout))
    assert torch.isfinite(out.loss)


def test_pretrained_checkpoint_is_loaded_and_resized(tmp_path, layout):
    torch.manual_seed(1)
    hf = LlamaForCausalLM(LlamaConfig(vocab_size=50, hidden_size=32, num_hidden_layers=1, num_attention_heads=2,
                                      num_key_value_heads=2, intermediate_size=64))
    hf.save_pretrained(tmp_path)
    config = vla_config("smoke")
    config.backbone = BackboneConfig(pretrained=str(tmp_path))  # default sizes ignored
    model = VLADecoder(config, layout)
    assert model.lm.config.vocab_size == layout.size
    assert model.lm.get_input_embeddings().weight.shape == (layout.size, 32)
    assert model.lm_head.weight.shape == (layout.size, 32)
    assert model.motion_query.shape == (32,)
    text = layout.ranges["text"]
    n = text.size  # 20 < 50 checkpoint rows
    for mine, theirs in ((model.lm.get_input_embeddings(), hf.get_input_embeddings()),
                         (model.lm_head, hf.get_output_embeddings())):
        torch.testing.assert_close(mine.weight[text.start : text.start + n], theirs.weight[:n])
    torch.testing.assert_close(model.lm.model.layers[0].mlp.up_proj.weight, hf.model.layers[0].mlp.up_proj.weight)
    assert torch.isfinite(model(_finetune_batch(layout)).loss)


@pytest.mark.parametrize("dtype, expected", [("float32", torch.float32), ("auto", torch.bfloat16)])
def test_pretrained_dtype(tmp_path, layout, dtype, expected):
    hf = LlamaForCausalLM(LlamaConfig(vocab_size=30, hidden_size=16, num_hidden_layers=1, num_attention_heads=2,
                                      num_key_value_heads=2, intermediate_size=32))
    hf.to(torch.bfloat16).save_pretrained(tmp_path)
    config = vla_config("smoke")
    config.backbone = BackboneConfig(pretrained=str(tmp_path), dtype=dtype)
    model = VLADecoder(config, layout)
    assert {p.dtype for p in model.parameters()} == {expected}
    out = model(_finetune_batch(layout))
    assert torch.isfinite(out.loss) and out.z_hat.dtype == expected


def test_auto_dtype_needs_a_checkpoint():
    with pytest.raises(ValueError, match="auto"):
        BackboneConfig(dtype="auto")


def test_config_from_mapping_and_checks():
    config = VLAConfig(backbone={"arch": "qwen2", "hidden_size": 64}, group_weights={"action": 1.0})
    assert isinstance(config.backbone, BackboneConfig) and config.backbone.arch == "qwen2"
    with pytest.raises(KeyError, match="unknown loss group"):
        VLAConfig(group_weights={"actions": 1.0})
    with pytest.raises(ValueError, match="divisible"):
        BackboneConfig(hidden_size=130, num_heads=4)


def test_cell_embedding_marks_where_a_code_sits(layout):
    """The same code in two cells of an image gets two embeddings; cells restart each image."""
    config = vla_config("smoke")
    model = VLADecoder(config, layout)
    g = config.image_tokens
    code = layout.to_global("visual", [3]).item()
    ids = torch.tensor([[layout.boi_id] + [code] * g + [layout.eoi_id, layout.boi_id] + [code] * g])
    e = model.embed(ids)[0]
    first, second = e[1 : 1 + g], e[3 + g :]
    assert not torch.allclose(first[0], first[1])
    torch.testing.assert_close(first, second)
    text = torch.tensor([[layout.bos_id]])
    torch.testing.assert_close(model.embed(text)[0, 0], model.lm.get_input_embeddings().weight[layout.bos_id])


def test_chunk_head_regresses_each_chunk_at_its_boa(model, layout):
    batch = _finetune_batch(layout, B=4)
    targets = torch.from_numpy(np.random.default_rng(1).uniform(-1, 1, (4, 2, 6)).astype(np.float32))
    config = dataclasses.replace(model.config, chunk_dim=6, chunk_weight=0.5)
    torch.manual_seed(0)
    chunked = VLADecoder(config, layout)
    chunked.load_state_dict(model.state_dict(), strict=False)
    out = chunked({**batch, "chunk_target": targets})
    hidden, _ = chunked.hidden_states(batch["input_ids"], batch["attention_mask"])
    pred = chunked.chunks_at_boa(hidden, batch["input_ids"]).reshape(4, 2, 6)
    l1 = (pred - targets).abs().mean()
    assert out.metrics["loss/chunk_l1"] == pytest.approx(l1.item(), rel=1e-5)
    assert out.loss.item() == pytest.approx(model.eval()(batch).loss.item() + 0.5 * l1.item(), rel=1e-4)
    with pytest.raises(ValueError, match="boa tokens"):
        chunked({**batch, "chunk_target": targets[:, :1]})
    with pytest.raises(ValueError, match="chunk_dim"):
        dataclasses.replace(model.config, chunk_dim=0, chunk_weight=1.0)
