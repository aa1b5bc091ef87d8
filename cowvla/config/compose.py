"""Compose the Hydra config for a command line and check it, turning every mistake into one line.

``compose(overrides)`` is what ``cowvla train``/``eval``/``data`` and the tests use: the real
config tree via Hydra's compose API, the dataclass schema, then cross-field checks. Any problem
raises :class:`cowvla.errors.UserError` naming the override or key and what is allowed.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from cowvla.artifacts import DAMAGE_POLICIES, VERIFY_LEVELS
from cowvla.benchmarks import benchmark_class
from cowvla.config.schema import SUITE_NAMES, register_schema
from cowvla.errors import UserError
from cowvla.paths import config_dir

CONFIG_NAME = "config"
# Groups that conf/config.yaml declares as `name: null`; Hydra rejects `+name=x` for them
# ("Multiple values"), so the documented `+ablation=x` is accepted by dropping the `+`.
NULL_DEFAULT_GROUPS = ("ablation",)


def normalize_overrides(overrides: Sequence[str]) -> list[str]:
    """Let ``+ablation=x`` and ``ablation=x`` mean the same thing."""
    out = []
    for item in overrides:
        if item.startswith("+") and item[1:].split("=", 1)[0] in NULL_DEFAULT_GROUPS:
            item = item[1:]
        out.append(item)
    return out


def group_options(group: str) -> list[str]:
    """Names of the YAML files of one config group (``conf/<group>/*.yaml``)."""
    return sorted(p.stem for p in (config_dir() / group).glob("*.yaml"))


def compose(overrides: Sequence[str] = (), config_name: str = CONFIG_NAME) -> DictConfig:
    """The resolved config for these overrides, validated; raises UserError on bad input."""
    register_schema()
    overrides = normalize_overrides(overrides)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
            cfg = hydra_compose(config_name=config_name, overrides=list(overrides))
    except (HydraException, OmegaConfBaseException, ValueError) as exc:
        raise UserError(_explain(exc, overrides)) from None
    finally:
        GlobalHydra.instance().clear()
    try:
        OmegaConf.resolve(cfg)
    except OmegaConfBaseException as exc:
        raise UserError(f"config: {_first_line(exc)}") from None
    validate(cfg)
    return cfg


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _explain(exc: BaseException, overrides: Sequence[str]) -> str:
    """One line for a composition failure, listing the allowed values where there are some."""
    # Hydra wraps the schema's ValidationError; its message carries the key and the type.
    text = str(exc) + ("\n" + str(exc.__cause__) if exc.__cause__ else "")
    missing = re.search(r"Could not find '([\w/]+)/(\w+)'", text) or re.search(
        r"In '[\w/]+': Could not load '([\w/]+)/(\w+)'", text
    )
    if missing:
        group, name = missing.group(1).strip("/"), missing.group(2)
        options = ", ".join(group_options(group)) or "(none)"
        return f"unknown {group} {name!r}: expected one of {options}"
    key = re.search(r"Key '([\w.]+)' is not in struct", text) or re.search(
        r"Could not override '([\w.]+)'", text
    )
    if key:
        return f"override {key.group(1)!r}: no such config key (check the spelling; `+key=value` adds a new one)"
    type_error = re.search(r"Value '(.*?)' (?:of type '.*?' )?could not be converted to (\w+)", text)
    if type_error:
        full_key = re.search(r"full_key: ([\w.]+)", text)
        where = full_key.group(1) if full_key else "a key"
        return f"override {where}={type_error.group(1)}: expected a value of type {type_error.group(2)}"
    return f"bad overrides {list(overrides)}: {_first_line(exc)}"


def validate(cfg: DictConfig) -> None:
    """Cross-field and range checks that a type schema cannot express.

    Values that pick an implementation (layouts, targets, extractors, policies) are checked by
    the registries that dispatch on them (`cowvla.stages.registry.check_choices`).
    """
    bench, ft, pre = cfg.benchmark, cfg.finetune, cfg.pretrain
    benchmark_class(bench.kind).check_config(cfg)  # what only the chosen benchmark can judge
    _check(ft.lambda1 >= 0, f"finetune.lambda1={ft.lambda1}: must be >= 0")
    _check(ft.lambda2 >= 0, f"finetune.lambda2={ft.lambda2}: must be >= 0")
    _check(ft.chunk_regression_weight >= 0,
           f"finetune.chunk_regression_weight={ft.chunk_regression_weight}: must be >= 0")
    _check(0 <= ft.image_shift < bench.image_size // 2,
           f"finetune.image_shift={ft.image_shift}: expected 0 <= shift < image_size / 2 = {bench.image_size // 2}")
    _check(ft.image_shift == 0 or cfg.model.vla.visual_features != "none",
           f"finetune.image_shift={ft.image_shift} shifts the frames the visual stem reads, but "
           "model.vla.visual_features=none has no stem: set a stem or image_shift=0")
    _check(ft.n_keyframes >= 1, f"finetune.n_keyframes={ft.n_keyframes}: N must be >= 1")
    _check(ft.chunk_len >= 1, f"finetune.chunk_len={ft.chunk_len}: l_a must be >= 1")
    _check(ft.demos_per_task is None or 1 <= ft.demos_per_task <= bench.demos_per_task,
           f"finetune.demos_per_task={ft.demos_per_task}: expected null or 1..benchmark.demos_per_task={bench.demos_per_task}")
    _check(ft.curve_every >= 0 and ft.curve_every % ft.optim.ckpt_every == 0,
           f"finetune.curve_every={ft.curve_every}: expected 0 (off) or a multiple of "
           f"finetune.optim.ckpt_every={ft.optim.ckpt_every} (curve points are taken at checkpoints)")
    _check(ft.curve_episodes_per_task >= 1,
           f"finetune.curve_episodes_per_task={ft.curve_episodes_per_task}: must be >= 1")
    _check(pre.latent_weight >= 0, f"pretrain.latent_weight={pre.latent_weight}: must be >= 0")
    _check(pre.clip_len >= 2, f"pretrain.clip_len={pre.clip_len}: a clip needs >= 2 frames")
    for name in bench.suites:
        _check(name in SUITE_NAMES, f"benchmark.suites: unknown suite {name!r}; expected some of {list(SUITE_NAMES)}")
    for name in cfg.eval.suites:
        _check(name in SUITE_NAMES, f"eval.suites: unknown suite {name!r}; expected some of {list(SUITE_NAMES)}")
    _choice("eval.initial_states", cfg.eval.initial_states, ("eval", "validation", "demos"))
    for row in cfg.reference.rows:
        _check(row in ("state_bc", "pixel_bc"), f"reference.rows: unknown reference policy {row!r}; expected some of state_bc, pixel_bc")
    for suite, indices in (bench.task_indices or {}).items():
        _check(suite in SUITE_NAMES, f"benchmark.task_indices: unknown suite {suite!r}; expected some of {list(SUITE_NAMES)}")
        _check(indices is None or (len(indices) > 0 and all(0 <= i < 10 for i in indices)),
               f"benchmark.task_indices.{suite}={indices if indices is None else list(indices)}: expected a non-empty list of task indices 0..9")
    if cfg.eval.initial_states == "demos":
        _check(cfg.eval.episodes_per_task <= bench.demos_per_task,
               f"eval.episodes_per_task={cfg.eval.episodes_per_task} with eval.initial_states=demos: "
               f"expected at most benchmark.demos_per_task={bench.demos_per_task}")
        missing = sorted(set(cfg.eval.suites) - set(bench.suites))
        _check(not missing, f"eval.suites has {missing} with eval.initial_states=demos; "
                            f"expected suites the demos cover, benchmark.suites={list(bench.suites)}")
    _choice("tracker.kind", cfg.tracker.kind, ("wandb", "none"))
    _choice("tracker.mode", cfg.tracker.mode, ("offline", "online", "disabled"))
    _choice("device", cfg.device, ("auto", "cpu", "cuda"))
    _choice("artifacts.verify", cfg.artifacts.verify, VERIFY_LEVELS)
    _choice("artifacts.on_damage", cfg.artifacts.on_damage, DAMAGE_POLICIES)
    _choice("perf.attention", cfg.perf.attention, ("sdpa", "eager"))
    _choice("perf.shard", cfg.perf.shard, ("none", "fsdp2"))
    _check(not (cfg.perf.compile and cfg.perf.shard == "fsdp2"),
           "perf.compile=true with perf.shard=fsdp2: compiling sharded layers is untested here; use one of them")
    if pre.layout == "latent_action":
        _check(cfg.lam.kind != "none", "pretrain.layout=latent_action needs lam=lapa or lam=villa_x")
    if pre.target == "wan":
        _check(cfg.lme.kind == "wan", "pretrain.target=wan needs lme=wan")
        _check((pre.clip_len - 1) % 4 == 0, f"pretrain.clip_len={pre.clip_len}: the Wan VAE needs 1+4k frames")
    if pre.target in ("motion", "structure"):
        _check(cfg.lme.kind == "vidtwin", f"pretrain.target={pre.target} needs lme=vidtwin")
    factor = _vq_downsample(cfg)
    if factor:
        _check(bench.image_size % factor == 0,
               f"benchmark.image_size={bench.image_size}: not divisible by the VQ tokenizer's patch size {factor}")


def _vq_downsample(cfg: DictConfig) -> int | None:
    vq = cfg.model.get("vq") if isinstance(cfg.model, DictConfig) else None
    if not vq or "block_out_channels" not in vq:
        return None
    return 2 ** (len(vq.block_out_channels) - 1)


def _choice(key: str, value: str, allowed: tuple[str, ...]) -> None:
    _check(value in allowed, f"{key}={value}: expected one of {', '.join(allowed)}")


def _check(ok: bool, message: str) -> None:
    if not ok:
        raise UserError(message)
