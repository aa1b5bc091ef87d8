"""``cowvla sweep NAME -m``: a paper table or grid as a Hydra multirun over one shared pipeline.

A sweep file (``sweeps/NAME.yaml``) gives ``base`` overrides and either ``points`` (an explicit
list of override lists), ``grid`` (a product) or ``optuna`` (a search space and an objective).
Each run is one Hydra job running the pipeline; every stage whose key the runs share is built
once (the λ grid pre-trains once) and a rerun after an interruption reuses what finished.
At the end the paper-shaped table of every finished run, runs of other ``--only`` calls
included (rows = ``rows`` keys, columns = suites + average, Wilson intervals), is written as
CSV, Markdown and LaTeX under ``paths.root/sweeps/NAME`` and logged to W&B in the sweep's group.
``--plan`` prints the runs and the artifacts they share. ``--dashboard`` serves an Optuna
study's storage with optuna-dashboard on 127.0.0.1.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from cowvla.config.compose import compose, normalize_overrides, validate
from cowvla.config.schema import register_schema
from cowvla.errors import UserError
from cowvla.paths import config_dir, sweep_names
from cowvla.stages.pipeline import plan_keys, run_pipeline
from cowvla.config.sweeps import load_sweep, results_table, run_configs, sweep_points
from cowvla.tracking import start_run

LAUNCHERS = ("serial", "joblib", "submitit_local", "slurm")
DASHBOARD_PORT = 8080


def _split_args(args: list[str]) -> tuple[str, bool, bool, list[int] | None, int | None, list[str]]:
    """(name, -m, --plan, --only indices, --dashboard port or None, overrides)."""
    if not args or args[0].startswith("-") or "=" in args[0]:
        raise UserError(f"sweep: name a sweep, one of {', '.join(sweep_names())}")
    name, rest = args[0], list(args[1:])
    only, port = None, None
    if "--port" in rest:
        i = rest.index("--port")
        value = rest[i + 1] if i + 1 < len(rest) else ""
        if not value.isdigit() or not 0 < int(value) < 65536:
            raise UserError(f"sweep: --port {value!r}; expected a TCP port number like 8080")
        port = int(value)
        del rest[i : i + 2]
    if "--dashboard" in rest:
        rest.remove("--dashboard")
        port = port or DASHBOARD_PORT
    elif port is not None:
        raise UserError("sweep: --port goes with --dashboard")
    if "--only" in rest:
        i = rest.index("--only")
        value = rest[i + 1] if i + 1 < len(rest) else ""
        if not value.replace(",", "").isdigit():
            raise UserError(f"sweep: --only {value!r}; expected run indices like 0,2,3")
        only = [int(v) for v in value.split(",")]
        del rest[i : i + 2]
    multirun, plan = "-m" in rest or "--multirun" in rest, "--plan" in rest
    overrides = [a for a in rest if a not in ("-m", "--multirun", "--plan")]
    unknown = [a for a in overrides if a.startswith("-")]
    if unknown:
        raise UserError(f"sweep: unknown option {unknown[0]}; expected -m, --plan, --only or --dashboard")
    return name, multirun, plan, only, port, overrides


def select_points(spec: DictConfig, only: list[int] | None) -> DictConfig:
    """The sweep restricted to the runs ``--only`` names (as an explicit points list)."""
    if only is None:
        return spec
    points = sweep_points(spec)
    bad = [i for i in only if not 0 <= i < len(points)]
    if bad or "optuna" in spec:
        raise UserError(f"sweep: --only {bad or only}: the sweep has runs 0..{len(points) - 1}" if bad
                        else "sweep: --only does not apply to an Optuna study")
    spec = OmegaConf.masked_copy(spec, [k for k in spec if k not in ("points", "grid")])
    spec.points = [points[i] for i in only]
    return spec


def _launcher(overrides: list[str]) -> tuple[str, list[str]]:
    rest, launcher = [], "serial"
    for item in overrides:
        if item.startswith("launcher=") or item.startswith("hydra/launcher="):
            launcher = item.split("=", 1)[1]
        else:
            rest.append(item)
    if launcher not in LAUNCHERS and launcher != "basic":
        raise UserError(f"launcher={launcher}: expected one of {', '.join(LAUNCHERS)}")
    return ("serial" if launcher == "basic" else launcher), rest


def print_plan(name: str, spec: DictConfig, overrides: list[str]) -> None:
    runs = run_configs(name, spec, overrides)
    keys = [plan_keys(cfg) for _, cfg in runs]
    print(f"sweep {name}: {len(runs)} runs")
    for i, ((point, _), k) in enumerate(zip(runs, keys)):
        print(f"  run {i}: {' '.join(point) or '(base)'}")
    shared = Counter((stage, key) for k in keys for stage, key in k.items())
    print("stage artifacts:")
    for stage in dict.fromkeys(s for k in keys for s in k):
        entries = [(key, n) for (s, key), n in shared.items() if s == stage]
        text = ", ".join(f"{key} x{n}" for key, n in entries)
        print(f"  {stage:<16} {len(entries)} artifact(s): {text}")


def sweep_job(cfg: DictConfig) -> float:
    """One Hydra job: validate, run the pipeline, return the sweep's objective."""
    validate(cfg)
    outcomes = run_pipeline(cfg, target="eval")
    metric = cfg.sweep.get("objective", "success/average")
    return float(outcomes["eval"].artifact.metrics[metric])


def study_storage(spec: DictConfig, sweep_dir: Path) -> str:
    """The study's storage URL: the sweep file's, else SQLite in the sweep's folder."""
    return spec.optuna.storage or f"sqlite:///{sweep_dir / 'optuna.db'}"


def serve_dashboard(name: str, spec: DictConfig, sweep_dir: Path, port: int) -> None:
    """optuna-dashboard on the study's storage, on 127.0.0.1 until interrupted."""
    from optuna_dashboard import run_server

    from hydra_plugins.cowvla_sweepers.optuna_sweeper import make_storage

    if "optuna" not in spec:
        raise UserError(f"sweep {name}: --dashboard serves an Optuna study; {name} has fixed runs")
    url = study_storage(spec, sweep_dir)
    local = url.removeprefix("sqlite:///") if url.startswith("sqlite:///") else url.removeprefix("journal:")
    if local != url and not Path(local).is_file():
        raise UserError(f"sweep {name}: no study storage at {local}; run `cowvla sweep {name} -m` first")
    print(f"optuna-dashboard on {url}: http://127.0.0.1:{port}/dashboard (Ctrl-C stops it)", flush=True)
    try:
        run_server(make_storage(url), host="127.0.0.1", port=port)
    except KeyboardInterrupt:
        pass


def _hydra_multirun(name: str, spec: DictConfig, overrides: list[str], launcher: str, root: Path) -> None:
    import hydra

    sweep_dir = root / "sweeps" / name
    argv = [*normalize_overrides([*spec.get("base", []), *overrides]), f"experiment={name}",
            f"launcher={launcher}", f"hydra.sweep.dir={sweep_dir}/jobs", "hydra.sweep.subdir=${hydra.job.num}"]
    if "optuna" in spec:
        opt = spec.optuna
        storage = study_storage(spec, sweep_dir)
        argv += ["hydra/sweeper=cowvla_optuna", f"hydra.sweeper.study_name={opt.study_name}",
                 f"hydra.sweeper.storage={storage}", f"hydra.sweeper.direction={opt.direction}",
                 f"hydra.sweeper.n_trials={opt.n_trials}", f"hydra.sweeper.seed={opt.seed}",
                 f"hydra.sweeper.params='{json.dumps(OmegaConf.to_container(opt.params))}'",
                 f"+sweep.objective={opt.objective}"]
    else:
        points = [normalize_overrides(p) for p in sweep_points(spec)]
        argv += ["hydra/sweeper=cowvla_list", f"+hydra.sweeper.points={json.dumps(points).replace(' ', '')}"]
    sweep_dir.mkdir(parents=True, exist_ok=True)
    register_schema()
    task = hydra.main(config_path=str(config_dir()), config_name="config", version_base="1.3")(sweep_job)
    saved = sys.argv
    sys.argv = [f"cowvla sweep {name}", "-m", *argv]
    try:
        task()
    except SystemExit as exc:
        if exc.code:
            raise UserError(f"sweep {name}: Hydra stopped (exit {exc.code}); see the messages above") from None
    finally:
        sys.argv = saved


def write_results(name: str, spec: DictConfig, overrides: list[str]) -> None:
    from cowvla._analysis.tables import success_table, write_measures, write_seed_spread, write_table

    long = results_table(name, spec, overrides)
    if long.empty:
        print(f"sweep {name}: no finished runs to tabulate")
        return
    cfg = compose([*spec.get("base", []), *overrides, f"experiment={name}"])
    out = Path(cfg.paths.root) / "sweeps" / name
    table = success_table(long, row_keys=list(spec.rows))
    files = write_table(table, out, name)
    measures_csv, measures_md = write_measures(long, list(spec.rows), out, name)
    spread = write_seed_spread(long, list(spec.rows), out, name) or ()
    print(files.md.read_text())
    print(measures_md.read_text())
    if spread:
        print(spread[1].read_text())
    print("tables:", *(str(f) for f in (files.csv, files.md, files.tex, measures_csv, measures_md, *spread)))
    if "plot" in spec:
        from cowvla._analysis.data_efficiency import plot_data_efficiency

        figure = plot_data_efficiency(long, spec.plot.x, spec.plot.lines, out, name)
        print(f"figure: {figure.png}")
    with start_run(cfg, "sweep", name, Path(cfg.paths.root) / cfg.paths.runs) as run:
        run.log_table(f"{name}_table", pd.read_csv(files.csv))


def usage() -> str:
    return (
        "usage: cowvla sweep NAME [-m] [--plan] [--only I,J] [launcher=serial|joblib|submitit_local|slurm] [OVERRIDES ...]\n"
        "       cowvla sweep NAME --dashboard [--port 8080] [OVERRIDES ...]\n\n"
        f"sweeps: {', '.join(sweep_names())}\n"
        "-m runs it as a Hydra multirun; --plan prints every run's overrides and the stage artifacts\n"
        "they share, running nothing; --only runs a subset of the runs by index (the table still covers\n"
        "every finished run of the sweep); --dashboard serves an Optuna sweep's study (its storage\n"
        "under paths.root/sweeps/NAME) with optuna-dashboard on 127.0.0.1."
    )


def run(args: list[str]) -> int:
    name, multirun, plan, only, port, overrides = _split_args(args)
    whole = load_sweep(name)
    spec = select_points(whole, only)
    launcher, overrides = _launcher(overrides)
    if port is not None:
        cfg = compose([*spec.get("base", []), *overrides])
        serve_dashboard(name, spec, Path(cfg.paths.root) / "sweeps" / name, port)
        return 0
    if plan:
        if "optuna" in spec:
            raise UserError(f"sweep {name}: an Optuna study has no fixed plan; run it with -m")
        print_plan(name, spec, overrides)
        return 0
    if not multirun:
        raise UserError(f"sweep {name}: add -m to run it, or --plan to list its runs")
    # Every run's config is checked before Hydra starts (an Optuna study's trials are not known yet).
    cfg = compose([*spec.get("base", []), *overrides])
    if "optuna" not in spec:
        run_configs(name, spec, overrides)
    _hydra_multirun(name, spec, overrides, launcher, Path(cfg.paths.root))
    if "optuna" not in spec:
        write_results(name, whole, overrides)  # every finished run, not only this call's
    return 0
