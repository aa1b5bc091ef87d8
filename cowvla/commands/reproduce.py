"""``cowvla reproduce``: the main job from an empty artifact root, once per seed, and its row with the spread.

    cowvla reproduce                        # +ablation=motion_cot, seeds 0,1,2, the default preset
    cowvla reproduce --seeds 0 threads=2    # one seed, as `make train` runs it
    cowvla reproduce --seeds 0,1 preset=smoke tracker=none

Each seed builds its whole chain in its own artifact root, ``<paths.root>/reproduce/seed<S>``,
which holds nothing the first time, so no stage is reused from another run: what it prints is
what a fresh clone gives. A rerun resumes those roots (stage versions enter every key, so only
what this checkout's code builds is reused). Each seed's checkpoint is scored on the fixed
evaluation states and on the validation seeds; the row, the mean ± standard deviation over
seeds and every interval are printed and written to ``<paths.root>/reproduce/reproduce.json``.
"""

from __future__ import annotations

import json
import statistics
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import write_json_atomic
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.stages.pipeline import run_pipeline

DEFAULT_SEEDS = (0, 1, 2)
MAIN_JOB = "+ablation=motion_cot"
RECORD = "reproduce.json"


def usage() -> str:
    return ("usage: cowvla reproduce [--seeds 0,1,2] [OVERRIDES ...]\n\n"
            "Run the main job (+ablation=motion_cot unless an ablation is given) from an empty artifact root\n"
            "for each seed, score it on the fixed states and the validation seeds, and print the row with\n"
            "its spread over seeds. Roots: <paths.root>/reproduce/seed<S> (a rerun resumes them).")


def _seeds(args: list[str]) -> tuple[tuple[int, ...], list[str]]:
    if "--seeds" not in args:
        return DEFAULT_SEEDS, args
    i = args.index("--seeds")
    value = args[i + 1] if i + 1 < len(args) else ""
    try:
        seeds = tuple(int(s) for s in value.split(","))
    except ValueError:
        raise UserError(f"--seeds {value!r}: expected comma-separated integers, e.g. --seeds 0,1,2") from None
    if len(set(seeds)) != len(seeds):
        raise UserError(f"--seeds {value}: a seed is listed twice")
    return seeds, args[:i] + args[i + 2:]


def _summary(outcomes: dict) -> dict:
    return json.loads((outcomes["eval"].artifact.path / "summary.json").read_text())


def _rate(summary: dict) -> str:
    a = summary["average"]
    return f"{a['success']:.3f} [{a['ci_low']:.2f}, {a['ci_high']:.2f}]"


def _spread(values: list[float]) -> str:
    mean = statistics.fmean(values)
    return f"{mean:.3f} ± {statistics.stdev(values):.3f}" if len(values) > 1 else f"{mean:.3f}"


def reproduce_seed(cfg: DictConfig) -> dict:
    """One seed's chain and its two evaluations: what its row needs."""
    began = time.perf_counter()
    outcomes = run_pipeline(cfg, target="eval")
    chain_seconds = time.perf_counter() - began
    validation = run_pipeline(OmegaConf.merge(cfg, {"eval": {"initial_states": "validation"}}), target="eval",
                              log=lambda line: None)
    return {"seed": cfg.seed, "root": cfg.paths.root, "threads": torch.get_num_threads(),
            "reused": [name for name, o in outcomes.items() if o.reused],
            "chain_seconds": round(chain_seconds, 1),
            "stage_seconds": {name: round(o.seconds, 1) for name, o in outcomes.items()},
            "fixed": _summary(outcomes), "validation": _summary(validation)}


def row_lines(ablation: str, preset: str, benchmark: str, runs: list[dict]) -> list[str]:
    """The README's main-job row: each seed with its intervals, then the spread over seeds."""
    episodes = runs[0]["fixed"]["average"]["n"]
    lines = [f"{ablation}, preset={preset}, benchmark={benchmark}, each seed from an empty artifact root:",
             f"{'seed':<6}{'threads':<9}{f'fixed states ({episodes} episodes)':<32}{'validation seeds':<26}chain",
             *(f"{r['seed']:<6}{r['threads']:<9}{_rate(r['fixed']):<32}{_rate(r['validation']):<26}"
               f"{r['chain_seconds'] / 60:.0f} min" + (f" (resumed: {len(r['reused'])} stages reused)" if r["reused"] else "")
               for r in runs)]
    fixed = [r["fixed"]["average"]["success"] for r in runs]
    validation = [r["validation"]["average"]["success"] for r in runs]
    lines.append(f"mean ± std over {len(runs)} seed(s): fixed {_spread(fixed)}, validation {_spread(validation)}")
    return lines


def run(args: list[str]) -> int:
    seeds, overrides = _seeds(args)
    if given := [o for o in overrides if o.startswith("seed=")]:
        raise UserError(f"{given[0]}: cowvla reproduce takes its seeds from --seeds (e.g. --seeds 0,1,2)")
    if not any(o.lstrip("+").startswith("ablation=") for o in overrides):
        overrides = [MAIN_JOB, *overrides]
    base = compose(overrides)  # bad overrides fail here, before any seed runs
    out = Path(base.paths.root) / "reproduce"
    runs = []
    for seed in seeds:
        print(f"cowvla reproduce: seed {seed} ({len(runs) + 1} of {len(seeds)}), artifact root {out / f'seed{seed}'}")
        cfg = compose([*overrides, f"seed={seed}", f"paths.root={out / f'seed{seed}'}", "reference.rows=[]"])
        runs.append(reproduce_seed(cfg))
        lines = row_lines(base.ablation, base.preset, base.benchmark.name, runs)
        write_json_atomic(out / RECORD, {"ablation": base.ablation, "preset": base.preset,
                                         "benchmark": base.benchmark.name, "overrides": overrides,
                                         "runs": runs, "row": lines})
    print("\n".join(row_lines(base.ablation, base.preset, base.benchmark.name, runs)))
    print(f"record: {out / RECORD}")
    return 0
