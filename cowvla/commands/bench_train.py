"""``cowvla bench train``: the VLA stages' training step, every variant side by side in one process.

    cowvla bench train [--variants a,b] [--stages pretrain,finetune] [--steps N] [--warmup W] [--profile]
                       [--compare perf.KEY=VALUE[,perf.KEY=VALUE]] [OVERRIDES]

For each variant (an ablation) and each stage it trains, the stage's own `setup` gives the
decoder and its batches; then, on the same batches from the same initial weights:

- the framework: the stage's own training loop (`vla_common.train_setup`: tracking, the perf
  levers as configured, checkpoints at the stage's interval) for W + N steps;
- a bare PyTorch loop (`throughput.bare_loop`): forward, loss, backward, clip, AdamW;
- the matmul peak of this machine in the training dtype, measured once at the start;
- with ``--compare perf.KEY=VALUE[,...]``, the framework again with those levers set (a fresh setup,
  the same batches), so its effect is a ratio measured in the same run.

It reports the median step after W warm-up steps, samples/s, tokens/s (real tokens), the
padding fraction, peak memory, model FLOPs per step (`throughput.FLOP_METHOD`), MFU, and
framework ÷ bare. After each fine-tuning row, the closed-loop policy of that decoder decides
for a batch of ``--eval-envs`` of the benchmark's environments (100; 0: off): policy decisions/s
(one decision is one FAST chunk for one environment: VQ-encode the frame, decode the chunk with
the KV cache). Output: a table on stdout, ``bench_train.json`` in the bench's run folder
(``paths.runs``), and that run's W&B mirror. Upstream artifacts (data, tokenizers, extractor,
latent-action model) are built or reused with 2 training steps each: a decoder step's cost
depends on their shapes, not their quality. Fine-tuning is timed from fresh weights
(``finetune.init_from_pretrain=false``), which costs the same as from pre-trained ones.
"""

from __future__ import annotations

import copy
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig, OmegaConf

from cowvla.artifacts import artifact_key, write_json_atomic
from cowvla.benchmarks import get_benchmark
from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.paths import ablation_names
from cowvla.stages import finetune, pretrain
from cowvla.stages.base import StageContext, plain
from cowvla.stages.pipeline import build_inputs, runs_root, store_for
from cowvla.stages.registry import STAGES
from cowvla.stages.vla_common import VLASetup, VLATraining, train_setup
from cowvla.tracking import start_run
from cowvla.training import throughput
from cowvla.training.batches import BatchOrder
from cowvla.training.loop import pick_device

DEFAULT_VARIANTS = ("wo_la", "lapa_style", "villa_x_style", "univla_style", "cot_vla_style", "motion", "motion_cot")
STAGE_MODULES = {"pretrain": pretrain, "finetune": finetune}
# Upstream stages trained just enough to exist: their outputs' shapes are what a decoder step sees.
UPSTREAM = ["tokenizer.vq.optim.steps=2", "lme.optim.steps=2", "lam.optim.steps=2"]
BENCH_FILE = throughput.BENCH_FILE
FLAGS = {"--variants": "a comma-separated list of ablations", "--stages": "pretrain and/or finetune",
         "--steps": "timed steps, an integer >= 1", "--warmup": "warm-up steps, an integer >= 0",
         "--eval-envs": "environments deciding together, an integer >= 0",
         "--compare": "perf.KEY=VALUE overrides, comma-separated (speed levers)"}


def parse(args: list[str]) -> tuple[dict, list[str]]:
    """``(options, overrides)`` from the command line; UserError naming the flag on bad input."""
    opts = {"variants": list(DEFAULT_VARIANTS), "stages": ["pretrain", "finetune"], "steps": 10, "warmup": 3,
            "profile": False, "eval-envs": 100, "compare": None}
    overrides, i = [], 0
    while i < len(args):
        arg = args[i]
        if arg == "--profile":
            opts["profile"] = True
        elif arg in FLAGS:
            if i + 1 >= len(args):
                raise UserError(f"bench train {arg}: expected {FLAGS[arg]} after it")
            opts[arg[2:]] = _flag_value(arg, args[i + 1])
            i += 1
        else:
            overrides.append(arg)
        i += 1
    return opts, overrides


def _flag_value(flag: str, value: str):
    if flag == "--compare":
        if not all(v.startswith("perf.") and "=" in v for v in value.split(",")):
            raise UserError(f"bench train --compare={value}: expected {FLAGS[flag]}")
        return value
    if flag in ("--steps", "--warmup", "--eval-envs"):
        low = 1 if flag == "--steps" else 0
        if not value.isdigit() or int(value) < low:
            raise UserError(f"bench train {flag}={value}: expected {FLAGS[flag]}")
        return int(value)
    items = [v for v in value.split(",") if v]
    allowed = ablation_names() if flag == "--variants" else list(STAGE_MODULES)
    bad = [v for v in items if v not in allowed]
    if bad or not items:
        raise UserError(f"bench train {flag}={value}: {bad[0] if bad else 'empty'} is not one of {', '.join(allowed)}")
    return items


def stage_config(variant: str, stage: str, overrides: list[str]) -> DictConfig:
    extra = ["finetune.init_from_pretrain=false"] if stage == "finetune" else []
    return compose([f"ablation={variant}", *UPSTREAM, *extra, *overrides])


def measure(cfg: DictConfig, stage: str, opts: dict, peak: dict, work: Path) -> dict:
    """One (variant, stage): build/reuse its inputs, set it up, time the framework and the bare loop."""
    device = pick_device(cfg.device)
    ctx = StageContext(cfg=cfg, store=store_for(cfg), inputs=build_inputs(cfg, stage, log=lambda line: None),
                       device=device)
    total = opts["warmup"] + opts["steps"]
    prepared = _timed_setup(ctx, stage, total)
    optim = prepared.optim
    order = BatchOrder(len(prepared.sequences), optim.batch_size, cfg.seed)
    batches = [_to(prepared.make_batch(order.draw(s)), device) for s in range(total)]
    memory = throughput.PeakMemory(device)

    bare_model = copy.deepcopy(VLATraining(prepared.model))
    memory.reset()
    bare = throughput.bare_loop(bare_model, batches, optim.lr, optim.weight_decay, optim.grad_clip, device)
    bare_peak, bare_base = memory.read(), memory.base
    top = None
    if opts["profile"]:
        few = batches[opts["warmup"]:opts["warmup"] + 3]
        top = throughput.profile_top(lambda: throughput.bare_loop(bare_model, few, optim.lr, optim.weight_decay,
                                                                  optim.grad_clip, device), len(few))
    del bare_model

    memory.reset()
    result = _framework(ctx, stage, prepared, work / f"{cfg.ablation}-{stage}")
    peak_gb, base_gb = memory.read(), memory.base
    compared = {}
    if opts["compare"]:
        lever = replace(ctx, cfg=OmegaConf.merge(cfg, OmegaConf.from_dotlist(opts["compare"].split(","))))
        other = _framework(lever, stage, _timed_setup(lever, stage, total), work / f"{cfg.ablation}-{stage}-compare")
        compared = {"compare": opts["compare"], "compare_step_s": throughput.median_after(other.step_seconds, opts["warmup"])}

    step = throughput.median_after(result.step_seconds, opts["warmup"])
    bare_step = throughput.median_after(bare, opts["warmup"])
    timed = batches[opts["warmup"]:]
    tokens, slots = np.sum([throughput.real_tokens(b) for b in timed], axis=0)
    flops = float(np.mean([throughput.decoder_flops(prepared.model, b) for b in timed]))
    batch_size = optim.batch_size
    return {
        "variant": cfg.ablation, "stage": stage, "batch_size": batch_size,
        "mean_length": tokens / len(timed) / batch_size, "padded_length": slots / len(timed) / batch_size,
        "parameters": prepared.model.num_parameters(),
        "step_s": step, "bare_step_s": bare_step, "overhead": step / bare_step,
        "samples_per_s": batch_size / step, "tokens_per_s": tokens / len(timed) / step,
        "padding_fraction": 1 - tokens / slots,
        "peak_memory_gb": peak_gb, "step_memory_gb": peak_gb - base_gb,
        "bare_peak_memory_gb": bare_peak, "bare_step_memory_gb": bare_peak - bare_base,
        "flops_per_step": flops, "mfu": flops / step / peak["flops_per_s"], "bare_mfu": flops / bare_step / peak["flops_per_s"],
        **({"profile": top} if top is not None else {}),
        **({**compared, "compare_speedup": step / compared["compare_step_s"]} if compared else {}),
        **(policy_decisions(ctx, prepared.model, opts["eval-envs"]) if stage == "finetune" and opts["eval-envs"] else {}),
    }


def _timed_setup(ctx: StageContext, stage: str, steps: int) -> VLASetup:
    """The stage's own setup, trained for ``steps`` steps."""
    prepared = STAGE_MODULES[stage].setup(ctx)
    return replace(prepared, optim=OmegaConf.merge(prepared.optim, {"steps": steps}))


def _framework(ctx: StageContext, stage: str, prepared: VLASetup, work: Path):
    """The stage's training loop (`vla_common.train_setup`) as the stage runs it, its tracking local to the bench."""
    local = OmegaConf.merge(ctx.cfg, {"tracker": {"kind": "none", "mode": "disabled"}})
    with start_run(local, stage, "bench", work.parent / "runs") as run:
        return train_setup(replace(ctx, tracker=run), prepared, work)


def policy_decisions(ctx: StageContext, model, num_envs: int, decisions: int = 3) -> dict:
    """Decisions/s of the decoder's closed-loop policy for ``num_envs`` environments of the
    benchmark at once (median over ``decisions`` decisions from the first frame; rendering not
    included); nothing where the benchmark's simulator is not installed."""
    cfg = ctx.cfg
    benchmark = get_benchmark(cfg.benchmark)
    if benchmark.simulator_missing() is not None:
        return {}
    policy = finetune.policy_of(ctx, model, benchmark)
    tasks = benchmark.tasks(list(cfg.eval.suites), plain(cfg.benchmark.task_indices))
    chosen = [tasks[i % len(tasks)] for i in range(num_envs)]
    env = benchmark.make_env(chosen, cfg.benchmark.image_size)
    obs = env.reset([benchmark.initial_states(task, 1)[0] for task in chosen])
    policy.reset(env.tasks)
    seconds = []
    for _ in range(decisions):
        began = time.perf_counter()
        policy.act(obs)  # an empty queue: all environments decide
        seconds.append(time.perf_counter() - began)
        for _ in range(cfg.finetune.chunk_len - 1):
            policy.act(obs)  # the rest of the chunk, open loop
    env.close()
    decide = throughput.median_after(seconds, 0)
    return {"eval_envs": num_envs, "decision_s": decide, "decisions_per_s": num_envs / decide}


def _to(batch: dict, device: torch.device) -> dict:
    return {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}


def table(rows: list[dict], peak: dict) -> str:
    head = (f"{'variant':<14}{'stage':<9}{'B':>4}{'len':>6}{'step ms':>9}{'bare ms':>9}{'fw/bare':>8}{'samples/s':>10}"
            f"{'tokens/s':>10}{'pad':>6}{'mem GB':>8}{'GFLOP':>8}{'MFU':>7}")
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['variant']:<14}{r['stage']:<9}{r['batch_size']:>4}{r['mean_length']:>6.0f}{1e3 * r['step_s']:>9.1f}"
                     f"{1e3 * r['bare_step_s']:>9.1f}{r['overhead']:>8.3f}{r['samples_per_s']:>10.1f}{r['tokens_per_s']:>10.0f}"
                     f"{r['padding_fraction']:>6.1%}{r['step_memory_gb']:>8.3f}{r['flops_per_step'] / 1e9:>8.2f}{r['mfu']:>7.1%}")
    lines.append(f"matmul peak: {peak['flops_per_s'] / 1e9:.1f} GFLOP/s ({peak['dtype']} {peak['size']}^3, "
                 f"{peak['threads']} thread(s)); mem GB: peak RSS during the steps minus RSS before them")
    lines += [f"{r['compare']}: {r['variant']} {r['stage']} step {1e3 * r['compare_step_s']:.1f} ms against "
              f"{1e3 * r['step_s']:.1f} ms, x{r['compare_speedup']:.2f} the speed" for r in rows if "compare" in r]
    lines += [f"policy decisions/s, {r['eval_envs']} environments deciding together: {r['variant']} "
              f"{r['decisions_per_s']:.1f}" for r in rows if "decisions_per_s" in r]
    return "\n".join(lines)


def bench_train_command(args: list[str]) -> dict:
    opts, overrides = parse(args)
    base = compose(overrides)
    if opts["compare"]:
        compose([*overrides, *opts["compare"].split(",")])  # a bad lever ends here, before anything runs
    if base.threads > 0:
        torch.set_num_threads(base.threads)
    peak = throughput.matmul_peak(pick_device(base.device))
    rows = []
    with tempfile.TemporaryDirectory(prefix="cowvla-bench-") as scratch:
        for variant in opts["variants"]:
            for stage in opts["stages"]:
                cfg = stage_config(variant, stage, overrides)
                if not STAGES[stage].enabled(cfg):
                    continue  # wo_la has no pre-training
                rows.append(measure(cfg, stage, opts, peak, Path(scratch)))
    result = {"rows": rows, "matmul_peak": peak, "flop_method": throughput.FLOP_METHOD, "options": opts,
              "overrides": overrides, "preset": base.preset, "device": str(pick_device(base.device)),
              "torch_threads": torch.get_num_threads(),
              "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
    key = artifact_key("bench", {"options": opts, "overrides": overrides}, {}, version=1)
    with start_run(base, "bench", key, runs_root(base)) as run:
        write_json_atomic(run.dir / BENCH_FILE, result)
        run.log_table("bench_train", pd.DataFrame([{k: v for k, v in r.items() if k != "profile"} for r in rows]))
        run.summarize({f"{r['variant']}/{r['stage']}/{k}": r[k] for r in rows
                       for k in ("samples_per_s", "tokens_per_s", "step_memory_gb", "mfu", "overhead")})
    print(table(rows, peak) if rows else "no variant of these trains the requested stages")
    for r in rows:
        for op in r.get("profile", []):
            print(f"  profile {r['variant']} {r['stage']}: {op['op']:<40} {op['self_cpu_ms']:8.2f} ms/step {op['share']:6.1%}")
    print(f"bench: {run.dir / BENCH_FILE}")
    return result

