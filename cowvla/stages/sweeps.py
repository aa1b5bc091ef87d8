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


def load_sweep(name: str) -> DictConfig:
    path = sweeps_dir() / f"{name}.yaml"
    if not path.is_file():
        raise UserError(f"unknown sweep {name!r}: expected one of {', '.join(sweep_names())}")
    spec = OmegaConf.load(path)
    kinds = [k for k in ("points", "grid", "optuna") if k in spec]
    if len(kinds) != 1:
        raise UserError(f"{path}: needs exactly one of points, grid, optuna; found {kinds or 'none'}")
    return spec


def sweep_points(spec: DictConfig) -> list[list[str]]:
    """The runs of a points/grid sweep, each a list of overrides."""
    if "points" in spec:
        return [list(p) for p in spec.points]
    if "grid" in spec:
        keys = list(spec.grid)
        return [[f"{k}={v}" for k, v in zip(keys, values)] for values in itertools.product(*(spec.grid[k] for k in keys))]
    return []


def run_configs(name: str, spec: DictConfig, overrides: list[str]) -> list[tuple[list[str], DictConfig]]:
    base = [*spec.get("base", []), *overrides, f"experiment={name}"]
    return [(point, compose([*base, *point])) for point in sweep_points(spec)]


def results_table(name: str, spec: DictConfig, overrides: list[str]) -> pd.DataFrame:
    """Long results (row keys, suite, successes, n) of every finished run of a points/grid sweep."""
    rows = list(spec.get("rows", []))
    records = []
    for point, cfg in run_configs(name, spec, overrides):
        artifact = store_for(cfg).get("eval", plan_keys(cfg)["eval"])
        if artifact is None:
            continue
        summary = json.loads((artifact.path / "summary.json").read_text())
        keys = {k: OmegaConf.select(cfg, k) for k in rows}
        for suite, r in summary["suites"].items():
            records.append({**keys, "suite": suite, "successes": r["successes"], "n": r["n"]})
    return pd.DataFrame(records)
