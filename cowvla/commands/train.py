"""``cowvla train``: build a variant's whole chain and print its success table.

The table puts the trained policy beside the scripted expert, the expert seen through the
policy's action interface (`expert_chunks`: its chunks through FAST, open loop), a random
policy and the learnability ladder's reference policies (``reference.rows``: `state_bc` from
the privileged state, `pixel_bc` from pixels), evaluated on the same fixed initial states (all
cached after their first run). Each learned row's training budget is printed under the table,
and the whole comparison is written to ``<paths.root>/summaries/<experiment>/<ablation>.json``.
Rows a benchmark cannot run (the tabletop expert on LIBERO) are left out. Where the benchmark's
simulator is not installed (LIBERO without ``.[libero]``) the chain stops after ``finetune``,
without the learning curve, and says how to evaluate the checkpoint elsewhere.

The pipeline (and with it torch) is imported by the functions that run it, so ``cowvla train
--help`` answers at once.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import write_json_atomic
from cowvla.paths import ablation_names

BASELINES = ("scripted", "expert_chunks", "random")


def _suite_rates(summary: dict) -> dict[str, dict]:
    return {**summary["suites"], "average": summary["average"]}


def comparison_table(columns: dict[str, dict], measure: str = "success") -> str:
    """Rows = suites + average, one column per policy: 'value [low, high]'; then the episode count.

    ``measure``: ``success`` (Wilson interval) or ``progress`` (the mean fraction of the task's
    predicates that hold at the end, normal interval): progress still ranks policies whose
    success is at the floor.
    """
    names = list(columns)
    rows = list(next(iter(columns.values())))
    width = max(len(n) for n in names) + 2
    head = f"{measure:<8}" + "".join(f"{n:>{max(width, 20)}}" for n in names)
    lines = [head, "-" * len(head)]
    for row in rows:
        cells = []
        for n in names:
            r = columns[n].get(row)
            if r is not None and measure == "progress":
                r = {"success": r["progress"]["mean"], **r["progress"]} if "progress" in r else None
            cells.append(f"{r['success']:.3f} [{r['ci_low']:.2f},{r['ci_high']:.2f}]" if r else "-")
        lines.append(f"{row:<8}" + "".join(f"{c:>{max(width, 20)}}" for c in cells))
    n = next(iter(columns.values()))["average"]["n"]
    interval = "Wilson 95% interval" if measure == "success" else "95% interval"
    lines.append(f"({measure} [{interval}], {n} episodes per policy)")
    return "\n".join(lines)


def _baseline_cfg(cfg: DictConfig, policy: str) -> DictConfig:
    """The config that evaluates ``policy`` on the same states as the trained policy (no videos)."""
    return OmegaConf.merge(cfg, {"eval": {"policy": policy, "n_videos": 0}})


def _summary(outcomes: dict) -> dict:
    return json.loads((outcomes["eval"].artifact.path / "summary.json").read_text())


def _budgets(outcomes: dict, stages: tuple[str, ...]) -> dict:
    """Stage -> what training it cost in this chain: steps, training examples drawn, seconds."""
    keys = ("steps", "samples_seen", "train_seconds")
    return {s: {k: outcomes[s].artifact.metrics.get(k) for k in keys} for s in stages if s in outcomes}


def _budget_line(row: str, stage: str, budget: dict) -> str:
    seen = budget["samples_seen"]
    samples = f", {seen:,} samples" if seen is not None else ""  # older artifacts do not record it
    name = row if row == stage else f"{row} {stage}"
    return f"  {name}: {budget['steps']} steps{samples}, {budget['train_seconds']:.0f}s of training"


def usage() -> str:
    return (
        "usage: cowvla train [OVERRIDES ...]\n\n"
        "Run data -> vq -> fast -> lme -> lam -> latents -> pretrain -> finetune -> eval for one variant,\n"
        "reusing every stage whose artifact already exists.\n\n"
        f"ablations (+ablation=NAME or ablation=NAME): {', '.join(ablation_names())}\n"
        "presets (preset=NAME): smoke, cpu (default), paper\n"
        "examples: cowvla train +ablation=motion_cot\n"
        "          cowvla train +ablation=motion_cot finetune.lambda2=0.01 stages.force=[finetune]\n"
        "          cowvla train ablation=wo_la preset=smoke tracker=none\n"
        "          torchrun --nproc_per_node=2 -m cowvla train +ablation=motion_cot   # DDP on every rank"
    )


def _ran_line(outcomes: dict) -> str:
    total = sum(o.seconds for o in outcomes.values())
    ran = [n for n, o in outcomes.items() if not o.reused]
    reused = [n for n, o in outcomes.items() if o.reused]
    return f"ran: {', '.join(ran) or '-'}; reused: {', '.join(reused) or '-'}; total {total:.1f}s"


def _train_without_simulator(cfg: DictConfig, name: str, reason: str) -> int:
    """The chain up to ``finetune``: what can be built where the benchmark's simulator is missing."""
    from cowvla.stages.pipeline import run_pipeline
    from cowvla.training import distributed

    if _is_main():
        print(f"note: {reason}; the chain stops after finetune, without the learning curve")
    cfg = OmegaConf.merge(cfg, {"finetune": {"curve_every": 0}})
    outcomes = run_pipeline(cfg, target="finetune")
    distributed.shutdown()
    if not _is_main():
        return 0
    print(_ran_line(outcomes))
    for stage, budget in _budgets(outcomes, ("pretrain", "finetune")).items():
        print(_budget_line(name, stage, budget))
    checkpoint = outcomes["finetune"].artifact.path
    print(f"checkpoint: {checkpoint}\nevaluate it where the simulator is installed: "
          f"cowvla eval benchmark={cfg.benchmark.name} checkpoint={checkpoint}")
    return 0


def _is_main() -> bool:
    return int(os.environ.get("RANK", "0")) == 0  # torchrun sets RANK; one process is rank 0


def run(overrides: list[str]) -> int:
    from cowvla.benchmarks import get_benchmark
    from cowvla.config.compose import compose
    from cowvla.stages.pipeline import concurrent, run_pipeline, run_pipelines
    from cowvla.training import distributed

    cfg = compose(overrides)
    name = cfg.ablation or "trained"
    if _is_main():
        print(f"cowvla train: ablation={cfg.ablation} preset={cfg.preset} experiment={cfg.experiment} "
              f"benchmark={cfg.benchmark.name}")
    benchmark = get_benchmark(cfg.benchmark)
    if (reason := benchmark.simulator_missing()) is not None:
        return _train_without_simulator(cfg, name, reason)
    baselines = [p for p in BASELINES + tuple(cfg.reference.rows) if p in benchmark.baselines]
    jobs = [(_baseline_cfg(cfg, policy), "eval") for policy in baselines] if cfg.eval.policy == "checkpoint" else []
    if concurrent(cfg):  # one process: the baselines' stages (the ladder's rows) run beside the chain's
        outcomes, *others = run_pipelines([(cfg, "eval"), *jobs])
    else:
        outcomes = run_pipeline(cfg, target="eval")
        # Under torchrun the ranks part here: the baselines and the tables are rank 0's, in one process.
        distributed.shutdown()
        if not _is_main():
            return 0
        others = [run_pipeline(job, target, log=lambda line: print(line) if "[ran" in line else None)
                  for job, target in jobs]
    print(_ran_line(outcomes))
    summary = _summary(outcomes)
    trained = f"{name} ({cfg.eval.policy})"
    columns = {trained: _suite_rates(summary)}
    record = {trained: {"summary": summary, "stage_seconds": {n: o.seconds for n, o in outcomes.items()},
                        "budget": _budgets(outcomes, ("pretrain", "finetune"))}}
    for (job, _), other in zip(jobs, others):
        policy = job.eval.policy
        columns[policy] = _suite_rates(_summary(other))
        record[policy] = {"summary": _summary(other), "budget": _budgets(other, (policy,))}
    print(comparison_table(columns))
    print(comparison_table(columns, "progress"))
    print("training budgets (samples: training examples drawn, steps x batch size):")
    for row, entry in record.items():
        for stage, budget in entry["budget"].items():
            print(_budget_line(name if row == trained else row, stage, budget))
    path = Path(cfg.paths.root) / "summaries" / cfg.experiment / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, {"ablation": cfg.ablation, "preset": cfg.preset, "policies": record})
    print(f"summary: {path}")
    return 0
