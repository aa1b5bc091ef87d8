"""The real config tree composes through Hydra; bad input becomes one clear UserError."""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from typing import get_args, get_type_hints

import pytest
from omegaconf import DictConfig, OmegaConf

from cowvla.benchmarks.metaworld import missing_simulator
from cowvla.config.compose import compose, group_options
from cowvla.config.schema import LIMITS, CowvlaConf
from cowvla.errors import UserError
from cowvla.paths import ablation_names, config_dir

GROUPS = ("benchmark", "tokenizer", "lme", "lam", "pretrain", "finetune", "eval", "tracker", "paths", "launcher", "preset")


# Options that only make sense together with another choice (the Wan latent needs its target).
COMPANIONS = {"lme=wan": ["pretrain.target=wan", "pretrain.clip_len=17"], "lam=none": []}


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_of_every_group_composes(group):
    for option in group_options(group):
        override = f"{group}={option}"
        if option.startswith("metaworld_") and missing_simulator() is not None:
            # Every stage of a Meta-World run needs its simulator: without it, composing stops with the fix.
            with pytest.raises(UserError, match="make metaworld-deps"):
                compose([override])
            continue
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


MODEL_FAMILIES = ("lam", "lme", "vla", "vq")  # conf/model/<family>: the config of cowvla/models/<family>


def test_every_preset_sizes_every_model_family_and_every_model_file_is_used():
    used = set()
    for preset in group_options("preset"):
        defaults = OmegaConf.load(config_dir() / "preset" / f"{preset}.yaml").defaults
        picked = {group.removeprefix("/model/"): option for entry in defaults if isinstance(entry, DictConfig)
                  for group, option in entry.items() if group.startswith("/model/")}
        assert sorted(picked) == list(MODEL_FAMILIES), preset
        used |= {f"{family}/{option}" for family, option in picked.items()}
    files = {f"{path.parent.name}/{path.stem}" for path in (config_dir() / "model").glob("*/*.yaml")}
    assert files == used


def test_one_model_family_can_be_swapped_from_the_command_line():
    cpu, mixed, smoke = (compose(o) for o in (["preset=cpu"], ["preset=cpu", "model/vla=smoke"], ["preset=smoke"]))
    assert mixed.model.vla.backbone == smoke.model.vla.backbone != cpu.model.vla.backbone
    assert mixed.model.vq == cpu.model.vq
    assert mixed.model.vla.image_size == mixed.benchmark.image_size == 64  # sizes that follow the benchmark still do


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
        (["finetune.n_keyframes=0"], "finetune.n_keyframes=0: must be >= 1"),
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


def _holds_numbers(hint) -> bool:
    return hint in (int, float) or any(_holds_numbers(arg) for arg in get_args(hint))


def _number_fields(schema: type, prefix: str = ""):
    hints = get_type_hints(schema)
    for spec in fields(schema):
        if is_dataclass(hints[spec.name]):
            yield from _number_fields(hints[spec.name], f"{prefix}{spec.name}.")
        elif _holds_numbers(hints[spec.name]):
            yield f"{prefix}{spec.name}", spec


def test_every_number_of_the_schema_says_which_values_it_may_take():
    numbers = dict(_number_fields(CowvlaConf))
    assert "finetune.optim.batch_size" in numbers and "benchmark.max_steps" in numbers
    assert [key for key, spec in numbers.items() if LIMITS not in spec.metadata] == []


def test_a_number_at_its_limit_is_accepted():
    cfg = compose(["finetune.optim.warmup_steps=0", "benchmark.perturb_prob=1", "eval.temperature=0", "threads=0"])
    assert (cfg.finetune.optim.warmup_steps, cfg.benchmark.perturb_prob) == (0, 1.0)


def test_checking_the_output_root_writes_nothing(tmp_path):
    compose([f"paths.root={tmp_path / 'new' / 'root'}"])
    assert list(tmp_path.iterdir()) == []


def test_a_command_that_only_reads_the_root_does_not_need_to_write_it():
    with pytest.raises(UserError, match="paths.root=/proc/cowvla: cannot create a folder in /proc"):
        compose(["paths.root=/proc/cowvla"])
    assert compose(["paths.root=/proc/cowvla"], writes=False).paths.root == "/proc/cowvla"  # e.g. cowvla runs
