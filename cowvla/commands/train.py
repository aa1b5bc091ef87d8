"""``cowvla train``: build a variant's whole chain and print its success table.

The table puts the trained policy beside the scripted expert, the expert seen through the
policy's action interface (`expert_chunks`: its chunks through FAST, open loop) and a random
policy, evaluated on the same fixed initial states (all cached after their first run).
"""

from __future__ import annotations

import json

from omegaconf import DictConfig, OmegaConf

from cowvla.config.compose import compose
from cowvla.paths import ablation_names
from cowvla.stages.pipeline import run_pipeline

BASELINES = ("scripted", "expert_chunks", "random")


def _suite_rates(summary: dict) -> dict[str, dict]:
    return {**summary["suites"], "average": summary["average"]}


def comparison_table(columns: dict[str, dict]) -> str:
    """Rows = suites + average, one column per policy: 'rate [low, high]' and the episode count."""
    names = list(columns)
    rows = list(next(iter(columns.values())))
    width = max(len(n) for n in names) + 2
    head = f"{'':<8}" + "".join(f"{n:>{max(width, 20)}}" for n in names)
    lines = [head, "-" * len(head)]
    for row in rows:
        cells = []
        for n in names:
            r = columns[n].get(row)
            cells.append(f"{r['success']:.3f} [{r['ci_low']:.2f},{r['ci_high']:.2f}]" if r else "-")
        lines.append(f"{row:<8}" + "".join(f"{c:>{max(width, 20)}}" for c in cells))
    n = next(iter(columns.values()))["average"]["n"]
    lines.append(f"(success rate [Wilson 95% interval], {n} episodes per policy)")
    return "\n".join(lines)


def _baseline(cfg: DictConfig, policy: str) -> dict:
    base = OmegaConf.merge(cfg, {"eval": {"policy": policy, "n_videos": 0}})
    outcome = run_pipeline(base, target="eval", log=lambda line: None)["eval"]
    return json.loads((outcome.artifact.path / "summary.json").read_text())


def usage() -> str:
    return (
        "usage: cowvla train [OVERRIDES ...]\n\n"
        "Run data -> vq -> fast -> lme -> lam -> latents -> pretrain -> finetune -> eval for one variant,\n"
        "reusing every stage whose artifact already exists.\n\n"
        f"ablations (+ablation=NAME or ablation=NAME): {', '.join(ablation_names())}\n"
        "presets (preset=NAME): smoke, cpu (default), paper\n"
        "examples: cowvla train +ablation=motion_cot\n"
        "          cowvla train +ablation=motion_cot finetune.lambda2=0.01 stages.force=[finetune]\n"
        "          cowvla train ablation=wo_la preset=smoke tracker=none"
    )


def run(overrides: list[str]) -> int:
    cfg = compose(overrides)
    print(f"cowvla train: ablation={cfg.ablation} preset={cfg.preset} experiment={cfg.experiment}")
    outcomes = run_pipeline(cfg, target="eval")
    total = sum(o.seconds for o in outcomes.values())
    ran = [n for n, o in outcomes.items() if not o.reused]
    reused = [n for n, o in outcomes.items() if o.reused]
    print(f"ran: {', '.join(ran) or '-'}; reused: {', '.join(reused) or '-'}; total {total:.1f}s")
    summary = json.loads((outcomes["eval"].artifact.path / "summary.json").read_text())
    columns = {f"{cfg.ablation or 'trained'} ({cfg.eval.policy})": _suite_rates(summary)}
    if cfg.eval.policy == "checkpoint":
        columns.update({name: _suite_rates(_baseline(cfg, name)) for name in BASELINES})
    print(comparison_table(columns))
    return 0
