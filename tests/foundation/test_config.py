"""The real config tree composes through Hydra; bad input becomes one clear UserError."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from cowvla.config.compose import compose, group_options
from cowvla.errors import UserError
from cowvla.paths import ablation_names, config_dir

GROUPS = ("benchmark", "tokenizer", "lme", "lam", "pretrain", "finetune", "eval", "tracker", "paths", "launcher", "preset")


# Options that only make sense together with another choice (the Wan latent needs its target).
COMPANIONS = {"lme=wan": ["pretrain.target=wan", "pretrain.clip_len=17"], "lam=none": []}


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_of_every_group_composes(group):
    for option in group_options(group):
        override = f"{group}={option}"
        cfg = compose([override, *COMPANIONS.get(override, [])])
        assert cfg.seed == 0
        OmegaConf.to_container(cfg, throw_on_missing=True)  # the YAML sets every key the schema types


@pytest.mark.parametrize("name", ablation_names())
def test_every_ablation_composes_with_and_without_plus(name):
    with_plus, without = compose([f"+ablation={name}"]), compose([f"ablation={name}"])
    assert with_plus.ablation == without.ablation == name
    for preset in group_options("preset"):
        OmegaConf.to_container(compose([f"ablation={name}", f"preset={preset}"]), throw_on_missing=True)
    text = (config_dir() / "ablation" / f"{name}.yaml").read_text()
    assert "Paper Table" in text.splitlines()[1]  # each file says which paper row it reproduces


def test_paper_preset_carries_the_paper_numbers():
    cfg = compose(["preset=paper", "+ablation=motion_cot"])
    assert (cfg.finetune.n_keyframes, cfg.finetune.chunk_len) == (2, 10)
    assert cfg.pretrain.clip_len == 16
    assert cfg.pretrain.optim.batch_size == 256 and cfg.pretrain.optim.steps == 10000
    assert cfg.finetune.optim.batch_size == 128 and cfg.finetune.optim.steps == 8000


def test_ablations_change_what_the_table_says():
    assert compose(["+ablation=motion"]).pretrain.use_vf is False
    assert compose(["+ablation=motion_cot"]).pretrain.use_vf is True
    assert compose(["+ablation=wo_la"]).pretrain.enabled is False
    assert compose(["+ablation=wan_latent"]).lme.kind == "wan"
    assert compose(["+ablation=lapa_style"]).lam.kind == "lapa"
    assert compose(["+ablation=univla_style"]).pretrain.n_frames == 6


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["+ablation=nope"], "unknown ablation 'nope': expected one of"),
        (["finetune.lamda1=1"], "override 'finetune.lamda1': no such config key"),
        (["finetune.lambda1=-0.5"], "finetune.lambda1=-0.5: must be >= 0"),
        (["finetune.n_keyframes=0"], "N must be >= 1"),
        (["finetune.curve_every=150"], "finetune.curve_every=150: expected 0 (off) or a multiple of finetune.optim.ckpt_every=100"),
        (["finetune.n_keyframes=two"], "finetune.n_keyframes=two: expected a value of type Integer"),
        (["lme=foo"], "unknown lme 'foo': expected one of vidtwin, wan"),
        (["benchmark.image_size=50"], "benchmark.image_size=50"),
        (["eval.suites=[spatial,kitchen]"], "unknown suite 'kitchen'"),
        (["ablation=motion_cot", "lme=wan"], "pretrain.target=motion needs lme=vidtwin"),
        (["eval.initial_states=train"], "eval.initial_states=train: expected one of eval, validation, demos"),
        (["eval.initial_states=demos", "eval.episodes_per_task=200"], "expected at most benchmark.demos_per_task=100"),
        (["eval.initial_states=demos", "benchmark.suites=[goal]"], "eval.suites has ['long', 'object', 'spatial']"),
    ],
)
def test_bad_input_is_one_line(overrides, expected):
    with pytest.raises(UserError) as info:
        compose(overrides)
    message = str(info.value)
    assert expected in message and "\n" not in message
