"""What a sweep file (``sweeps/NAME.yaml``) asks for: its runs' configs and their finished results.

A sweep gives ``base`` overrides and either ``points`` (an explicit list of override lists),
``grid`` (a product) or ``optuna`` (a search space and an objective). Each run's stage keys
come from the stage graph, so the results of finished runs are found without running anything.
"""

from __future__ import annotations

import itertools
import json

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.paths import sweep_names, sweeps_dir
from cowvla.stages.pipeline import plan_keys, store_for


OPTUNA_PARAM_TYPES = ("float", "int", "categorical")  # what the cowvla_optuna sweeper can suggest
OPTUNA_DEFAULTS = {"storage": None, "seed": 0}  # study_name defaults to the sweep's name


def load_sweep(name: str) -> DictConfig:
    """The sweep file ``sweeps/NAME.yaml``, checked before anything runs (an Optuna space included)."""
    path = sweeps_dir() / f"{name}.yaml"
    if not path.is_file():
        raise UserError(f"unknown sweep {name!r}: expected one of {', '.join(sweep_names())}")
    try:
        spec = OmegaConf.load(path)
    except Exception as exc:  # YAML's own errors: which line, and what the parser expected
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark else ""
        raise UserError(f"{path}:{where}: not valid YAML ({getattr(exc, 'problem', None) or exc}); "
                        "expected a sweep file like sweeps/lambda_grid.yaml") from None
    if not isinstance(spec, DictConfig):
        raise UserError(f"{path}: a YAML list; expected a mapping with base and one of points, grid, optuna")
    kinds = [k for k in ("points", "grid", "optuna") if k in spec]
    if len(kinds) != 1:
        raise UserError(f"{path}: needs exactly one of points, grid, optuna; found {kinds or 'none'}")
    if "optuna" in spec:
        spec.optuna = _checked_study(path, name, spec.optuna)
    return spec


def _checked_study(path, name: str, study: DictConfig) -> DictConfig:
    """The ``optuna:`` block with its defaults filled in; a UserError naming the first bad key."""
    missing = [k for k in ("direction", "objective", "n_trials", "params") if k not in study]
    if missing:
        raise UserError(f"{path}: optuna.{missing[0]} is missing; expected direction, objective, n_trials, params")
    if study.direction not in ("maximize", "minimize"):
        raise UserError(f"{path}: optuna.direction={study.direction}; expected maximize or minimize")
    if not isinstance(study.n_trials, int) or study.n_trials < 1:
        raise UserError(f"{path}: optuna.n_trials={study.n_trials}; expected a positive integer")
    if not isinstance(study.params, DictConfig) or not study.params:
        raise UserError(f"{path}: optuna.params; expected a mapping from config key to {{type, low, high}} or {{type: categorical, choices}}")
    for key, param in study.params.items():
        where = f"{path}: optuna.params.{key}"
        kind = param.get("type", "float") if isinstance(param, DictConfig) else None
        if kind not in OPTUNA_PARAM_TYPES:
            raise UserError(f"{where}: type {kind!r}, expected one of {', '.join(OPTUNA_PARAM_TYPES)}")
        if kind == "categorical":
            if not param.get("choices"):
                raise UserError(f"{where}: expected a non-empty list of choices")
            continue
        low, high = param.get("low"), param.get("high")
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or not low < high:
            raise UserError(f"{where}: low={low}, high={high}; expected two numbers with low < high")
    return OmegaConf.merge({"study_name": name, **OPTUNA_DEFAULTS}, study)


def sweep_points(spec: DictConfig) -> list[list[str]]:
    """The runs of a points/grid sweep, each a list of overrides."""
    if "points" in spec:
        return [list(p) for p in spec.points]
    if "grid" in spec:
        keys = list(spec.grid)
        return [[f"{k}={v}" for k, v in zip(keys, values)] for values in itertools.product(*(spec.grid[k] for k in keys))]
    return []


def run_configs(name: str, spec: DictConfig, overrides: list[str]) -> list[tuple[list[str], DictConfig]]:
    """Each run's overrides and its composed, checked config; a UserError names the run."""
    base = [*spec.get("base", []), *overrides, f"experiment={name}"]
    runs = []
    for i, point in enumerate(sweep_points(spec)):
        try:
            runs.append((point, compose([*base, *point])))
        except UserError as exc:
            raise UserError(f"sweep {name} run {i} ({' '.join(point)}): {exc}") from None
    return runs


def results_table(name: str, spec: DictConfig, overrides: list[str]) -> pd.DataFrame:
    """Long results of every finished run of a points/grid sweep: one record per run and suite
    with the row keys, the run's ``seed``, ``suite``, ``successes`` and ``n``, and the measures
    that rank runs below full success: ``progress`` and ``distance`` (mean, ``_low``, ``_high``
    of its interval, ``_n`` episodes; NaN where the suite has none) and ``grasp_successes`` /
    ``grasp_n``."""
    rows = list(spec.get("rows", []))
    records = []
    for point, cfg in run_configs(name, spec, overrides):
        artifact = store_for(cfg).get("eval", plan_keys(cfg)["eval"])
        if artifact is None:
            continue
        summary = json.loads((artifact.path / "summary.json").read_text())
        keys = {k: OmegaConf.select(cfg, k) for k in rows}
        for suite, r in summary["suites"].items():
            records.append({**keys, "seed": cfg.seed, "suite": suite, "successes": r["successes"], "n": r["n"],
                            **_mean_columns("progress", r.get("progress")),
                            **_mean_columns("distance", r.get("final_distance")),
                            "grasp_successes": r.get("grasp", {}).get("successes", 0),
                            "grasp_n": r.get("grasp", {}).get("n", 0)})
    return pd.DataFrame(records)


def _mean_columns(name: str, measure: dict | None) -> dict:
    """A summary's ``{mean, ci_low, ci_high, n}`` as flat ``name``, ``name_low``, ``name_high``, ``name_n``."""
    if not measure:
        return {name: float("nan"), f"{name}_low": float("nan"), f"{name}_high": float("nan"), f"{name}_n": 0}
    return {name: measure["mean"], f"{name}_low": measure["ci_low"], f"{name}_high": measure["ci_high"],
            f"{name}_n": measure["n"]}
