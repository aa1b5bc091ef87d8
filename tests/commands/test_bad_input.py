"""The bad-input catalogue: every row is a command a user might type, ending in exit 2 and one line.

Each row runs the real CLI ``main()`` in this process (a subprocess per row would cost seconds of
interpreter start each; ``test_cli.py`` runs a few rows through the real entry point) and checks
the exit code, that stderr is exactly one line naming the problem and what is expected, and that
nothing was written under ``paths.root``. docs/bad-input.md lists the rows.
"""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from cowvla.cli import main
from cowvla.data.lerobot import write_dataset
from cowvla.paths import sweeps_dir
from tests.conftest import REPO
from tests.data.conftest import synthetic_episode
from tests.benchmarks.libero_files import write_libero_file

# A broken sweep file per name, for rows that point COWVLA_SWEEPS_DIR at them.
BAD_SWEEPS = {
    "bad_space": "base: []\noptuna:\n  direction: maximize\n  objective: success/average\n  n_trials: 2\n"
                 "  params:\n    finetune.lambda1: {type: gaussian, low: 0, high: 1}\n",
    "bad_range": "base: []\noptuna:\n  direction: maximize\n  objective: success/average\n  n_trials: 2\n"
                 "  params:\n    finetune.lambda1: {type: float, low: 1.0, high: 0.0}\n",
    "bad_yaml": "base: [\noptuna: {params: }\n",
    "no_objective": "base: []\noptuna: {direction: maximize, n_trials: 2, params: {seed: {type: int, low: 0, high: 3}}}\n",
    "no_kind": "base: []\n",
    "bad_point": "base: []\npoints:\n  - [finetune.lambda1=0.1]\n  - [finetune.lambda1=-1]\nrows: [finetune.lambda1]\n",
}


def _artifact(folder: Path, stage: str, files: dict[str, str] | None = None) -> Path:
    """A folder with a manifest claiming ``stage`` and listing ``files`` (name -> sha256, none written)."""
    folder.mkdir(parents=True)
    (folder / "manifest.json").write_text(json.dumps({"stage": stage, "files": files or {}}))
    return folder


def _garbled_manifest(folder: Path) -> Path:
    """An artifact folder whose manifest was cut short (a half-finished copy)."""
    folder.mkdir(parents=True)
    (folder / "manifest.json").write_text('{"stage": "finetune", "fil')
    return folder


def _lerobot_without_info(folder: Path) -> Path:
    (folder / "data").mkdir(parents=True)
    return folder


def _lerobot_with_garbled_info(folder: Path) -> Path:
    (folder / "meta").mkdir(parents=True)
    (folder / "meta" / "info.json").write_text("{codebase_version: v3.0")
    return folder


def _lerobot_truncated(folder: Path, part: str) -> Path:
    """A real two-episode LeRobot dataset whose ``part`` parquet file was cut in half (a half-finished copy)."""
    write_dataset(folder, [synthetic_episode(i, 5) for i in range(2)], fps=10, progress=False)
    path = next(folder.glob(f"{part}/**/*.parquet" if part != "meta" else "meta/tasks.parquet"))
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return folder


def _libero(folder: Path, flaw: str) -> Path:
    """A LIBERO demo file (two demos) with one flaw: a deleted key, a group missing, an instruction missing, a short array."""
    import h5py

    path = write_libero_file(folder, "put the bowl on the plate")
    with h5py.File(path, "r+") as f:
        if flaw == "no_wrist":
            del f["data/demo_1/obs/eye_in_hand_rgb"]
        elif flaw == "no_data":
            f.move("data", "demos")
        elif flaw == "no_instruction":
            f["data"].attrs["problem_info"] = json.dumps({"problem_name": "libero"})
        elif flaw == "short_frames":
            frames = f["data/demo_0/obs/agentview_rgb"][()]
            del f["data/demo_0/obs/agentview_rgb"]
            f["data/demo_0/obs"].create_dataset("agentview_rgb", data=frames[:-1])
    return path


def _file(path: Path) -> Path:
    path.write_text("not a folder")
    return path


def _unused_port_url() -> str:
    """The address of a loopback port nothing listens on (taken, then let go)."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        return f"ws://127.0.0.1:{taken.getsockname()[1]}"


def _not_hdf5(folder: Path) -> Path:
    folder.mkdir(parents=True)
    (folder / "demo.hdf5").write_text("not an HDF5 file")
    return folder / "demo.hdf5"


# (id, arguments, what the one line must say, an optional maker of a file the arguments name ({input}))
CATALOGUE = [
    # the command line
    ("unknown-subcommand", ["frobnicate"], "unknown subcommand 'frobnicate'; expected one of", None),
    ("runs-bad-format", ["runs", "--format", "xml"], "--format xml: expected one of table, csv, md, json", None),
    ("runs-unknown-flag", ["runs", "--colour"], "unknown option --colour; expected --group", None),
    ("runs-show-unknown-run", ["runs", "show", "no_such_run"], "runs show no_such_run: no run", None),
    ("runs-rerun-unknown-run", ["runs", "rerun", "no_such_run"], "runs rerun no_such_run: no run", None),
    ("bench-unknown", ["bench", "gpu"], "bench: expected one of", None),
    ("bench-train-unknown-variant", ["bench", "train", "--variants", "motion,nope"],
     "bench train --variants=motion,nope: nope is not one of", None),
    ("bench-train-bad-steps", ["bench", "train", "--steps", "0"], "bench train --steps=0: expected timed steps, an integer >= 1", None),
    ("bench-train-bad-compare", ["bench", "train", "--compare", "threads=2"], "bench train --compare=threads=2: expected perf.KEY=VALUE overrides, comma-separated", None),
    ("bench-lme-bad-steps", ["bench", "lme", "--steps", "0"], "bench lme --steps=0: expected timed steps, an integer >= 1", None),
    ("bench-lme-bad-compare", ["bench", "lme", "--compare", "perceptual"],
     "bench lme --compare=perceptual: expected KEY=VALUE overrides, comma-separated", None),
    ("bench-lme-clip-shape", ["bench", "lme", "--compare", "lme.optim.batch_size=4"],
     "bench lme --compare: every setting must keep the clip's shape", None),
    ("data-no-action", ["data"], "data: expected one of generate, info", None),
    ("artifacts-no-action", ["artifacts"], "artifacts: expected one of verify", None),
    ("artifacts-unknown", ["artifacts", "verify", "vq/0123"], "artifacts verify vq/0123: no such artifact", None),
    ("reproduce-bad-seeds", ["reproduce", "--seeds", "0,one"], "--seeds '0,one': expected comma-separated integers", None),
    ("reproduce-seed-override", ["reproduce", "seed=3"], "seed=3: cowvla reproduce takes its seeds from --seeds", None),
    ("sweep-no-name", ["sweep"], "sweep: name a sweep, one of", None),
    # Meta-World's config (checked before the simulator is looked for)
    ("metaworld-unknown-task", ["eval", "benchmark=metaworld_mt10", "benchmark.tasks.mt10=[reach-v3,fly-v3]"],
     "benchmark.tasks.mt10: unknown task 'fly-v3'; expected Meta-World task names", None),
    ("metaworld-unknown-camera", ["eval", "benchmark=metaworld_mt10", "benchmark.views=[nocam]"],
     "benchmark.views=['nocam']: expected distinct Meta-World cameras, some of corner", None),
    ("metaworld-image-size", ["eval", "benchmark=metaworld_mt10", "benchmark.image_size=1000"],
     "benchmark.image_size=1000: expected 16..480", None),
    ("sweep-unknown", ["sweep", "lambda_gird", "-m"], "unknown sweep 'lambda_gird': expected one of", None),
    ("sweep-unknown-flag", ["sweep", "lambda_grid", "--dry"], "unknown option --dry; expected -m, --plan, --only or --dashboard", None),
    ("sweep-only-out-of-range", ["sweep", "lambda_grid", "--only", "99"], "the sweep has runs 0..", None),
    ("sweep-bad-launcher", ["sweep", "lambda_grid", "-m", "launcher=kubernetes"], "launcher=kubernetes: expected one of", None),
    ("analyze-unknown", ["analyze", "mood"], "unknown analysis 'mood': expected one of", None),
    ("analyze-bench-missing", ["analyze", "efficiency", "analysis.bench={input}"], "bench.json: no such file; expected a bench_train.json",
     lambda d: d / "bench.json"),
    # overrides
    ("unknown-ablation", ["train", "+ablation=nope"], "unknown ablation 'nope': expected one of", None),
    ("unknown-preset", ["train", "preset=huge"], "unknown preset 'huge': expected one of cpu, paper, smoke", None),
    ("unknown-group-option", ["train", "lme=foo"], "unknown lme 'foo': expected one of vidtwin, wan", None),
    ("misspelt-key", ["train", "finetune.lamda1=0.1"], "override 'finetune.lamda1': no such config key", None),
    ("ill-typed-int", ["train", "finetune.n_keyframes=two"], "finetune.n_keyframes=two: expected a value of type Integer", None),
    ("ill-typed-seed", ["train", "seed=abc"], "seed=abc: expected a value of type Integer", None),
    ("negative-weight", ["train", "finetune.lambda2=-1"], "finetune.lambda2=-1.0: must be >= 0", None),
    ("zero-keyframes", ["train", "finetune.n_keyframes=0"], "finetune.n_keyframes=0: must be >= 1", None),
    ("clutter-out-of-range", ["train", "benchmark.clutter=2"], "benchmark.clutter=2.0: must be >= 0 and <= 1", None),
    ("negative-batch-size", ["train", "finetune.optim.batch_size=-4"], "finetune.optim.batch_size=-4: must be >= 1", None),
    ("negative-steps", ["train", "pretrain.optim.steps=-1"], "pretrain.optim.steps=-1: must be >= 0", None),
    ("zero-learning-rate", ["train", "tokenizer.vq.optim.lr=0"], "tokenizer.vq.optim.lr=0.0: must be > 0", None),
    ("zero-grad-clip", ["train", "lme.optim.grad_clip=0"], "lme.optim.grad_clip=0.0: must be > 0", None),
    ("zero-checkpoint-interval", ["train", "finetune.optim.ckpt_every=0"], "finetune.optim.ckpt_every=0: must be >= 1", None),
    ("negative-warmup", ["train", "reference.pixel_bc.optim.warmup_steps=-1"],
     "reference.pixel_bc.optim.warmup_steps=-1: must be >= 0", None),
    ("bench-negative-batch-size", ["bench", "train", "pretrain.optim.batch_size=-4"], "pretrain.optim.batch_size=-4: must be >= 1", None),
    ("rate-out-of-range", ["train", "benchmark.perturb_prob=1.5"], "benchmark.perturb_prob=1.5: must be >= 0 and <= 1", None),
    ("fraction-out-of-range", ["train", "tokenizer.fast.holdout_fraction=1"],
     "tokenizer.fast.holdout_fraction=1.0: must be >= 0 and < 1", None),
    ("text-vocab-below-alphabet", ["train", "tokenizer.text.vocab_size=10"], "tokenizer.text.vocab_size=10: must be >= 69", None),
    ("zero-clip-stride", ["train", "lme.clip_stride=0"], "lme.clip_stride=0: must be >= 1", None),
    ("zero-eval-episodes", ["eval", "eval.episodes_per_task=0"], "eval.episodes_per_task=0: must be >= 1", None),
    ("negative-temperature", ["eval", "eval.temperature=-1"], "eval.temperature=-1.0: must be >= 0", None),
    ("negative-threads", ["train", "threads=-1"], "threads=-1: must be >= 0", None),
    ("task-index-out-of-range", ["train", "benchmark.task_indices={spatial:[0,12]}"],
     "benchmark.task_indices.spatial=[0, 12]: expected a non-empty list of task indices 0..9", None),
    ("empty-suites", ["eval", "eval.suites=[]"], "eval.suites=[]: expected some of ['spatial', 'object', 'goal', 'long']", None),
    ("analyze-zero-clusters", ["analyze", "motion-clusters", "analysis.k=0"], "analysis.k=0: must be >= 1", None),
    ("unknown-state-encoder", ["train", "reference.state_bc.encoder=cnn"],
     "reference.state_bc.encoder=cnn: expected one of mlp, entities", None),
    ("image-size-unrendered", ["train", "benchmark.image_size=40"], "benchmark.image_size=40: the renderer makes", None),
    ("image-size-vq-grid", ["train", "benchmark.image_size=48", "model.vq.block_out_channels=[16,16,32,32,64,64]"],
     "benchmark.image_size=48: not divisible by the VQ tokenizer's patch size 32", None),
    ("unknown-suite", ["eval", "eval.suites=[spatial,kitchen]"], "eval.suites: unknown suite 'kitchen'", None),
    ("unknown-policy", ["eval", "policy=oracle"], "eval.policy=oracle: expected one of", None),
    ("unknown-device", ["train", "device=tpu"], "device=tpu: expected one of auto, cpu, cuda", None),
    ("unknown-verify-level", ["train", "artifacts.verify=sometimes"], "artifacts.verify=sometimes: expected one of size, full", None),
    ("unknown-attention", ["train", "perf.attention=flash"], "perf.attention=flash: expected one of sdpa, eager", None),
    ("unknown-shard", ["train", "perf.shard=fsdp"], "perf.shard=fsdp: expected one of none, fsdp2", None),
    ("compile-with-fsdp2", ["train", "perf.compile=true", "perf.shard=fsdp2"], "perf.compile=true with perf.shard=fsdp2: compiling sharded", None),
    ("unknown-force-stage", ["train", "stages.force=[finetuning]"], "stages.force: unknown stage(s) ['finetuning']", None),
    ("incompatible-choices", ["train", "+ablation=motion_cot", "lme=wan"], "pretrain.target=motion needs lme=vidtwin", None),
    ("layout-without-lam", ["train", "+ablation=lapa_style", "lam=none"], "pretrain.layout=latent_action needs lam=lapa or lam=villa_x", None),
    ("wan-clip-frames", ["train", "+ablation=wan_latent", "lme.clip_len=16"],
     "model.wan (lme=wan): Wan VAE clips need 1+4k frames (e.g. 17), got num_frames=16", None),
    ("root-cannot-be-made", ["train", "paths.root=/proc/cowvla"],
     "paths.root=/proc/cowvla: cannot create a folder in /proc (", None),
    ("root-is-a-file", ["eval", "paths.root={input}/outputs"], "root.txt is a file; expected a folder you can write to",
     lambda d: _file(d / "root.txt")),
    ("artifacts-cannot-be-made", ["train", "paths.artifacts=/proc/cowvla"],
     "paths.artifacts=/proc/cowvla: cannot create a folder in /proc", None),
    ("analysis-out-cannot-be-made", ["analyze", "motion-clusters", "analysis.out=/proc/cowvla"],
     "analysis.out=/proc/cowvla: cannot create a folder in /proc", None),
    # files the overrides point at
    ("checkpoint-missing", ["eval", "checkpoint={input}"], "not an artifact (no manifest.json)", lambda d: d / "nothing"),
    ("checkpoint-wrong-stage", ["eval", "checkpoint={input}"], "a 'vq' artifact; expected a finetune artifact",
     lambda d: _artifact(d / "vq_artifact", "vq")),
    ("checkpoint-damaged", ["eval", "checkpoint={input}"], "damaged artifact: ",
     lambda d: _artifact(d / "ft_artifact", "finetune", {"model/model.safetensors": "0" * 64})),
    ("checkpoint-garbled-manifest", ["eval", "checkpoint={input}"], "manifest.json: unreadable (JSONDecodeError",
     lambda d: _garbled_manifest(d / "ft_artifact")),
    ("dataset-missing", ["data", "info", "{input}"], "dataset directory does not exist", lambda d: d / "no_such_dataset"),
    ("lerobot-without-info", ["data", "info", "{input}"], "meta/info.json", lambda d: _lerobot_without_info(d / "ds")),
    ("lerobot-garbled-info", ["data", "info", "{input}"], "meta/info.json", lambda d: _lerobot_with_garbled_info(d / "ds")),
    ("lerobot-truncated-tasks", ["data", "info", "{input}"], "meta/tasks.parquet: not a readable parquet file",
     lambda d: _lerobot_truncated(d / "ds", "meta")),
    ("lerobot-truncated-episodes", ["data", "info", "{input}"], "file-000.parquet: not a readable parquet file",
     lambda d: _lerobot_truncated(d / "ds", "meta/episodes")),
    ("lerobot-truncated-data", ["data", "info", "{input}"], "data/chunk-000/file-000.parquet: not a readable parquet file",
     lambda d: _lerobot_truncated(d / "ds", "data")),
    ("import-no-format", ["data", "import"], "data import: expected a format, one of libero", None),
    ("import-no-out", ["data", "import", "libero", "{input}"], "data import libero: expected files and --out DIR",
     lambda d: _libero(d, "none")),
    ("import-file-missing", ["data", "import", "libero", "{input}", "--out", "{input}.ds"],
     "no_such_demo.hdf5: file does not exist; expected a LIBERO demo file", lambda d: d / "no_such_demo.hdf5"),
    ("import-not-hdf5", ["data", "import", "libero", "{input}", "--out", "{input}.ds"], "demo.hdf5: not an HDF5 file",
     lambda d: _not_hdf5(d / "files")),
    ("import-no-data-group", ["data", "import", "libero", "{input}", "--out", "{input}.ds"], "group 'data' missing",
     lambda d: _libero(d, "no_data")),
    ("import-no-instruction", ["data", "import", "libero", "{input}", "--out", "{input}.ds"],
     "data attribute 'problem_info' has no 'language_instruction'", lambda d: _libero(d, "no_instruction")),
    ("import-missing-key", ["data", "import", "libero", "{input}", "--out", "{input}.ds"],
     "data/demo_1/obs/eye_in_hand_rgb missing", lambda d: _libero(d, "no_wrist")),
    ("import-length-mismatch", ["data", "import", "libero", "{input}", "--out", "{input}.ds"],
     "data/demo_0/obs/agentview_rgb has 11 steps but data/demo_0/actions has 12", lambda d: _libero(d, "short_frames")),
    ("libero-source-missing", ["train", "benchmark=libero_spatial", "data.source={input}"],
     "no_such_dataset: no imported dataset (meta/info.json missing)", lambda d: d / "no_such_dataset"),
    ("libero-bad-view", ["train", "benchmark=libero_spatial", "benchmark.views=[wrist]"],
     "benchmark.views=['wrist']: expected agentview first, then optionally wrist", None),
    ("optuna-unknown-param-type", ["sweep", "bad_space", "-m"], "optuna.params.finetune.lambda1: type 'gaussian', expected one of float, int, categorical", None),
    ("optuna-empty-range", ["sweep", "bad_range", "-m"], "optuna.params.finetune.lambda1: low=1.0, high=0.0; expected", None),
    ("optuna-missing-key", ["sweep", "no_objective", "-m"], "optuna.objective is missing; expected", None),
    ("sweep-file-not-yaml", ["sweep", "bad_yaml", "-m"], "bad_yaml.yaml: line 3: not valid YAML", None),
    ("sweep-file-without-runs", ["sweep", "no_kind", "--plan"], "needs exactly one of points, grid, optuna", None),
    ("sweep-bad-point", ["sweep", "bad_point", "-m"], "sweep bad_point run 1 (finetune.lambda1=-1): finetune.lambda1=-1.0: must be >= 0", None),
    # serving
    ("serve-no-checkpoint", ["serve"], "serve: expected checkpoint=DIR, a finetune, pixel_bc or state_bc artifact folder", None),
    ("serve-bad-port", ["serve", "--port", "70000"], "serve --port 70000: expected a port number 0..65535", None),
    ("serve-wrong-stage", ["serve", "checkpoint={input}"], "a 'vq' artifact; expected one of finetune, pixel_bc, state_bc",
     lambda d: _artifact(d / "vq_artifact", "vq")),
    ("bench-serve-bad-clients", ["bench", "serve", "--clients", "1,0"],
     "bench serve --clients=1,0: expected client counts, comma-separated integers >= 1", None),
    ("eval-remote-no-address", ["eval", "policy=remote"], "eval.policy=remote: expected eval.remote=ws://HOST:PORT", None),
    ("eval-remote-unreachable", ["eval", "policy=remote", "eval.remote={input}"],
     "cannot reach a policy server (ConnectionRefusedError", lambda d: _unused_port_url()),
]


@pytest.fixture
def sweeps(tmp_path: Path, monkeypatch) -> None:
    """The shipped sweeps plus the broken ones above, in a folder outside paths.root."""
    folder = tmp_path / "sweeps"
    folder.mkdir()
    for shipped in sweeps_dir().glob("*.yaml"):
        (folder / shipped.name).write_text(shipped.read_text())
    for name, text in BAD_SWEEPS.items():
        (folder / f"{name}.yaml").write_text(text)
    monkeypatch.setenv("COWVLA_SWEEPS_DIR", str(folder))


@pytest.mark.parametrize("case", CATALOGUE, ids=[row[0] for row in CATALOGUE])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case, tmp_path: Path, sweeps, capsys, monkeypatch):
    _, args, expected, make_input = case
    inputs, root = tmp_path / "inputs", tmp_path / "root"
    inputs.mkdir(), root.mkdir()
    given = make_input(inputs) if make_input else None
    args = [a.replace("{input}", str(given)) for a in args]
    monkeypatch.chdir(root)  # anything written to the working directory would show up too
    own_root = args[0] == "frobnicate" or any(a.startswith("paths.root=") for a in args)
    code = main([*args, *([] if own_root else [f"paths.root={root}"])])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1 and expected in lines[0], err
    assert sorted(p.name for p in root.rglob("*")) == []


def test_the_docs_list_every_row_of_the_catalogue():
    page = (REPO / "docs" / "bad-input.md").read_text()
    listed = [line.split("|")[1].strip() for line in page.splitlines() if line.startswith("| ") and "---" not in line]
    assert listed[1:] == [row[0] for row in CATALOGUE]  # listed[0] is the table's head
