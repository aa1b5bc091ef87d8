"""``cowvla bench``: speed and size figures, each measured inside one process, side by side.

- ``env``: environment steps/s with rendering: the tabletop's batched loop at 1, 16 and 64
  environments; a simulator benchmark (``benchmark=libero_spatial``) one environment of its
  first task, random actions, with the seconds to build and reset it (LIBERO: and with the shadow
  map at the model's size and off, and the frames' mean difference); Meta-World
  (``benchmark=metaworld_mt10``): recording scripted episodes with the shadow map off and on,
  and evaluation's stepping and rendering, with estimates of the demos' and 500 episodes' CPU time.
- ``tokenize``: VQ encoding frames/s and FAST chunks/s on the benchmark's data.
- ``paper``: the ``paper`` preset's decoder parameter count and sequence lengths (no training).
- ``train``: every variant's VLA training step: time, throughput, memory, MFU, overhead
  (`cowvla.commands.bench_train`; prints its own table).
- ``lme``: the extractor's training step under the configured loss and under ``--compare``
  settings (`cowvla.commands.bench_lme`).
- ``stages``: the chain up to a node (default pretrain) from the same data, serial and then with
  independent stages side by side (`cowvla.stages.scheduler`), wall time of each and the ratio.
- ``serve``: a served policy's decisions/s and p50/p99 latency over loopback for 1 and 8
  clients, beside the same policy in process (`cowvla.commands.bench_serve`).
"""

from __future__ import annotations

import json
import time

import torch

from cowvla.config.compose import compose
from cowvla.errors import UserError

def bench_env_command(overrides: list[str]) -> dict:
    from cowvla.benchmarks import get_benchmark
    from cowvla.envs.tabletop.bench import bench_env

    cfg = compose(overrides)
    torch.set_num_threads(1)
    if cfg.benchmark.kind == "metaworld":
        benchmark = get_benchmark(cfg.benchmark)
        benchmark.tasks(list(cfg.benchmark.suites))  # says how to install the simulator where it is missing
        from cowvla.benchmarks import metaworld_sim

        return metaworld_sim.speed(benchmark, cfg)
    if cfg.benchmark.kind == "libero":
        benchmark, suite = get_benchmark(cfg.benchmark), list(cfg.benchmark.suites)[0]
        return {**simulator_speed(benchmark, suite, cfg.benchmark.image_size), "shadow_map": benchmark.shadow_cost(suite)}
    return {f"num_envs={n}": bench_env(n, cfg.benchmark.image_size) for n in (1, 16, 64)}


def simulator_speed(benchmark, suite: str, image_size: int, steps: int = 20, seed: int = 0) -> dict:
    """One environment of ``suite``'s first task: seconds to build it and to reset it (settling
    included), then ``steps`` random actions: steps/s with every camera rendered."""
    import numpy as np

    task = benchmark.tasks([suite])[0]
    start = time.perf_counter()
    env = benchmark.make_env([task], image_size)
    built = time.perf_counter()
    env.reset(benchmark.initial_states(task, 1))
    reset = time.perf_counter()
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        env.step(rng.uniform(-1, 1, (1, benchmark.action_dim)))
    elapsed = time.perf_counter() - reset
    env.close()
    return {"benchmark": benchmark.name, "task": f"{suite}/{task.name}", "steps_per_s": steps / elapsed,
            "step_ms": 1000 * elapsed / steps, "build_s": built - start, "reset_s": reset - built,
            "steps": steps, "image_size": image_size, "views": list(benchmark.views)}


def bench_tokenize_command(overrides: list[str]) -> dict:
    from cowvla.data.lerobot import LeRobotDataset
    from cowvla.data.samplers import action_chunks
    from cowvla.models.vq.model import VisualTokenizer
    from cowvla.stages.fast import chunks_at_every_step
    from cowvla.data.frames import load_split, to_tensor
    from cowvla.stages.pipeline import run_pipeline
    from cowvla.stages.vq import model_config
    from cowvla.tokenizers.fast import FastTokenizer

    cfg = compose(overrides)
    data_dir = run_pipeline(cfg, target="data")["data"].artifact.path
    frames = load_split(data_dir / "demos").frames[:512]
    model = VisualTokenizer(model_config(cfg)).eval()
    with torch.no_grad():
        start = time.perf_counter()
        model.encode_ids(to_tensor(frames))
        vq_seconds = time.perf_counter() - start
    demos = LeRobotDataset(data_dir / "demos")
    fast = FastTokenizer.fit(action_chunks(demos, cfg.finetune.chunk_len), cfg.tokenizer.fast.vocab_size,
                             cfg.tokenizer.fast.scale)
    chunks = chunks_at_every_step(demos, cfg.finetune.chunk_len)
    start = time.perf_counter()
    fast.encode(chunks)
    fast_seconds = time.perf_counter() - start
    return {"vq_frames_per_s": len(frames) / vq_seconds, "vq_frames": len(frames),
            "fast_chunks_per_s": len(chunks) / fast_seconds, "fast_chunks": len(chunks),
            "torch_threads": torch.get_num_threads()}


def bench_paper_command(overrides: list[str]) -> dict:
    """Instantiate the paper's decoder on the meta device: sizes without allocating 8.5B weights."""
    from cowvla.models.lme.config import LMEConfig
    from cowvla.models.vla.config import VLAConfig, paper_layout
    from cowvla.models.vla.decoder import VLADecoder
    from cowvla.stages.base import plain

    cfg = compose(["preset=paper", *overrides])
    lme = LMEConfig(**plain(cfg.model.vidtwin))
    vq_tokens = (cfg.model.vq.image_size // 2 ** (len(cfg.model.vq.block_out_channels) - 1)) ** 2
    with torch.device("meta"):
        decoder = VLADecoder(VLAConfig(**{**plain(cfg.model.vla), "latent_dim": lme.motion_dim}), paper_layout())
    text, fast = 16, 15  # typical instruction and FAST chunk lengths
    frame = vq_tokens + 2  # boi ... eoi
    pre = 1 + text + frame + 1 + frame + 1
    n = cfg.finetune.n_keyframes
    ft = 1 + text + n * frame + 1 + n * (fast + 2) + 1
    return {"decoder_parameters": decoder.num_parameters(), "D_m": lme.motion_dim,
            "z_s_shape": list(lme.structure_shape), "z_m_shape": list(lme.motion_shape),
            "vq_tokens_per_frame": vq_tokens, "pretrain_sequence_length": pre, "finetune_sequence_length": ft,
            "N": n, "l_a": cfg.finetune.chunk_len, "lambda1": cfg.finetune.lambda1, "lambda2": cfg.finetune.lambda2,
            "f": cfg.lme.clip_len}


def bench_train_command(args: list[str]) -> None:
    from cowvla.commands.bench_train import bench_train_command as bench_train

    bench_train(args)


def bench_lme_command(args: list[str]) -> dict:
    from cowvla.commands.bench_lme import bench_lme_command as bench_lme

    return bench_lme(args)


def bench_serve_command(args: list[str]) -> dict:
    from cowvla.commands.bench_serve import bench_serve_command as bench_serve

    return bench_serve(args)


def bench_stages_command(args: list[str]) -> dict:
    """The chain up to ``--target`` (default: pretrain) from the same data, built one stage after
    the other in one process and then with independent stages side by side (`perf.concurrent_stages`):
    wall seconds of each, each stage's seconds, and the ratio. The data are built once, outside both."""
    import shutil
    import tempfile
    from pathlib import Path

    from cowvla.stages.pipeline import run_pipeline
    from cowvla.stages.registry import STAGES
    from cowvla.stages.scheduler import core_budget

    target, overrides = "pretrain", list(args)
    if "--target" in overrides:
        at = overrides.index("--target")
        if at + 1 >= len(overrides) or overrides[at + 1] not in STAGES:
            raise UserError(f"bench stages --target: expected one of {', '.join(STAGES)}")
        target = overrides[at + 1]
        del overrides[at:at + 2]
    cfg = compose(overrides)
    root = Path(cfg.paths.root)
    root.mkdir(parents=True, exist_ok=True)
    result = {"target": target, "threads": core_budget(cfg)}
    with tempfile.TemporaryDirectory(prefix="bench-stages-", dir=root) as scratch:
        shared = Path(scratch) / "data"
        run_pipeline(compose([*overrides, f"paths.root={shared}", "perf.concurrent_stages=false"]), target="data",
                     log=lambda line: None)
        for mode, concurrent in (("serial", False), ("concurrent", True)):
            mode_root = Path(scratch) / mode
            (mode_root / cfg.paths.artifacts).mkdir(parents=True)
            (mode_root / cfg.paths.artifacts / "data").symlink_to(shared / cfg.paths.artifacts / "data")
            mode_cfg = compose([*overrides, f"paths.root={mode_root}", f"perf.concurrent_stages={str(concurrent).lower()}"])
            started = time.perf_counter()
            outcomes = run_pipeline(mode_cfg, target=target)
            result[mode] = {"wall_s": round(time.perf_counter() - started, 1),
                            "stages_s": {n: round(o.seconds, 1) for n, o in outcomes.items() if not o.reused}}
            shutil.rmtree(mode_root)
    result["serial_over_concurrent"] = round(result["serial"]["wall_s"] / result["concurrent"]["wall_s"], 3)
    return result


# name -> function of the remaining arguments: a dict printed as JSON, or None (printed its own table)
BENCHMARKS = {"env": bench_env_command, "tokenize": bench_tokenize_command, "paper": bench_paper_command,
              "train": bench_train_command, "lme": bench_lme_command, "serve": bench_serve_command,
              "stages": bench_stages_command}


def usage() -> str:
    return (f"usage: cowvla bench WHAT [OVERRIDES ...]\n\nbenchmarks: {', '.join(BENCHMARKS)}\n"
            "  cowvla bench train [--variants a,b] [--stages pretrain,finetune] [--steps N] [--warmup W] [--profile]\n"
            "  cowvla bench lme [--steps N] [--warmup W] [--compare KEY=VALUE[,KEY=VALUE]]...\n"
            "  cowvla bench serve [checkpoint=DIR] [--clients 1,8] [--decisions N] [--warmup W]\n"
            "  cowvla bench stages [--target NODE]   # the chain serial, then independent stages side by side")


def run(args: list[str]) -> int:
    if not args or args[0] not in BENCHMARKS:
        raise UserError(f"bench: expected one of {', '.join(BENCHMARKS)}")
    result = BENCHMARKS[args[0]](args[1:])
    if result is not None:
        print(json.dumps(result, indent=2, default=float))
    return 0
