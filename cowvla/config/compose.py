"""Compose the Hydra config for a command line and check it, turning every mistake into one line.

``compose(overrides)`` is what every command (``train``, ``eval``, ``sweep``, ``bench``, ...)
and the tests use: the real config tree via Hydra's compose API, the dataclass schema, then
`validate`, every check a config gets, before any stage runs. Any problem raises
:class:`cowvla.errors.UserError` naming the override or key and what is allowed.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from cowvla.artifacts import DAMAGE_POLICIES, VERIFY_LEVELS
from cowvla.benchmarks import benchmark_class
from cowvla.config.schema import check_limits, register_schema
from cowvla.errors import UserError
from cowvla.paths import config_dir
from cowvla.stages.registry import check_config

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


def compose(overrides: Sequence[str] = (), config_name: str = CONFIG_NAME, writes: bool = True) -> DictConfig:
    """The resolved config for these overrides, validated; raises UserError on bad input.

    ``writes``: the command writes under ``paths.root``, so its folders must be writable (False
    for those that only read it, such as ``cowvla runs``: a read-only archive still lists)."""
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
    validate(cfg, writes)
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


def validate(cfg: DictConfig, writes: bool = True) -> None:
    """Every check a config gets before anything runs, in one place (`compose` calls it).

    Each number against its `Limits` in the schema; what only the chosen benchmark can judge;
    values that pick an implementation, and what each one needs, against the registries that
    dispatch on them (`cowvla.stages.registry.check_config`); the cross-field rules below; last,
    where the command ``writes``, that the output folders can be written.
    """
    check_limits(cfg)
    bench, ft = cfg.benchmark, cfg.finetune
    benchmark_class(bench.kind).check_config(cfg)
    check_config(cfg)
    _check(ft.image_shift < bench.image_size // 2,
           f"finetune.image_shift={ft.image_shift}: expected 0 <= shift < image_size / 2 = {bench.image_size // 2}")
    _check(ft.image_shift == 0 or cfg.model.vla.visual_features != "none",
           f"finetune.image_shift={ft.image_shift} shifts the frames the visual stem reads, but "
           "model.vla.visual_features=none has no stem: set a stem or image_shift=0")
    _check(ft.demos_per_task is None or ft.demos_per_task <= bench.demos_per_task,
           f"finetune.demos_per_task={ft.demos_per_task}: expected null or 1..benchmark.demos_per_task={bench.demos_per_task}")
    _check(ft.curve_every % ft.optim.ckpt_every == 0,
           f"finetune.curve_every={ft.curve_every}: expected 0 (off) or a multiple of "
           f"finetune.optim.ckpt_every={ft.optim.ckpt_every} (curve points are taken at checkpoints)")
    sizes = benchmark_class(bench.kind).suite_sizes(cfg)
    for key in ("benchmark.suites", "eval.suites"):
        names = list(OmegaConf.select(cfg, key))
        _check(bool(names), f"{key}=[]: expected some of {list(sizes)}")
        for name in names:
            _check(name in sizes, f"{key}: unknown suite {name!r}; expected some of {list(sizes)}")
    _choice("eval.initial_states", cfg.eval.initial_states, ("eval", "validation", "demos"))
    for row in cfg.reference.rows:
        _check(row in ("state_bc", "pixel_bc"), f"reference.rows: unknown reference policy {row!r}; expected some of state_bc, pixel_bc")
    _choice("reference.state_bc.encoder", cfg.reference.state_bc.encoder, ("mlp", "entities"))
    for suite, indices in (bench.task_indices or {}).items():
        _check(suite in sizes, f"benchmark.task_indices: unknown suite {suite!r}; expected some of {list(sizes)}")
        _check(indices is None or (len(indices) > 0 and all(0 <= i < sizes[suite] for i in indices)),
               f"benchmark.task_indices.{suite}={indices if indices is None else list(indices)}: "
               f"expected a non-empty list of task indices 0..{sizes[suite] - 1}")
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
    factor = _vq_downsample(cfg)
    if factor:
        _check(bench.image_size % factor == 0,
               f"benchmark.image_size={bench.image_size}: not divisible by the VQ tokenizer's patch size {factor}")
    if writes:
        _check_output_folders(cfg)


def _check_output_folders(cfg: DictConfig) -> None:
    """Each folder a command writes under can be written, so a typo'd root ends here, not after a stage."""
    root = Path(cfg.paths.root)
    folders = {"paths.root": root, "paths.artifacts": root / cfg.paths.artifacts, "paths.runs": root / cfg.paths.runs}
    if cfg.analysis.out is not None:
        folders["analysis.out"] = Path(cfg.analysis.out)
    for key, folder in folders.items():
        reason = _unwritable(folder)
        _check(reason is None, f"{key}={OmegaConf.select(cfg, key)}: {reason}; expected a folder you can write to")


def _unwritable(folder: Path) -> str | None:
    """Why ``folder`` cannot hold outputs, or None. Its nearest existing ancestor is tried with an
    empty folder made and removed at once, so the check leaves nothing behind (and, unlike
    `os.access`, tells the truth for root, read-only mounts and /proc)."""
    existing = folder.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        return f"{existing} is a file"
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".cowvla-write-check-", dir=existing))
    except OSError as exc:
        return f"cannot create a folder in {existing} ({exc.strerror})"
    return None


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
