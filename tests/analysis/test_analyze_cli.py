"""``cowvla analyze``: finding inputs, one-line errors, and every analysis writing its files.

Fast tier: errors through the real CLI on an empty root; the extractor analyses on a tiny
hand-made store (an untrained extractor over a few recorded episodes); efficiency, sensitivity
and tables on hand-made run registries and eval artifacts. Slow tier: one real smoke chain
(``cowvla train +ablation=motion_cot preset=smoke``) per module, then each analysis on it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from cowvla._analysis.clips import evenly, most_moving_start, replay_arm_masks, spread_windows
from cowvla._analysis.future_frames import future_prompt
from cowvla._analysis.registry import ANALYSES
from cowvla.artifacts import ArtifactStore, write_json_atomic
from cowvla.commands.analyze import run as analyze_command
from cowvla.config.sweeps import load_sweep, run_configs
from cowvla.data.lerobot import LeRobotDataset, write_dataset
from cowvla.envs.tabletop import collect_episodes, get_task
from cowvla.errors import UserError
from cowvla.stages.data import split_seed
from cowvla.models.lme.vidtwin import LatentMotionExtractor
from cowvla.models.vla.sequences import build_multiframe_pretrain, build_pretrain
from cowvla.stages.base import MODEL_DIR
from cowvla.stages.pipeline import plan_keys
from cowvla.tokenizers.vocab import VocabLayout
from tests.conftest import SMOKE, run_cli
from tests.presets import lme_config

BENCHMARK = {"seed": 0, "perturb_prob": 0.3}  # the slice of the data config the analyses read


def _one_line_error(result) -> str:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == 2 and len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


# --- errors through the CLI ----------------------------------------------------------------------

def test_missing_lme_artifact_exits_2_with_one_line_and_writes_nothing(tmp_path):
    line = _one_line_error(run_cli("analyze", "motion-clusters", f"paths.root={tmp_path}"))
    assert "no VidTwin lme artifact under" in line and "analysis.lme=DIR" in line
    assert list(tmp_path.iterdir()) == []


def test_unknown_analysis_exits_2_listing_the_choices(tmp_path):
    line = _one_line_error(run_cli("analyze", "motion-cluster", f"paths.root={tmp_path}"))
    assert "unknown analysis 'motion-cluster'" in line
    assert all(name in line for name in ANALYSES)


@pytest.mark.parametrize(
    "args, expected",
    [
        ([], "name an analysis"),
        (["future-frames"], "no pretrain run of cot_vla_style, motion_cot, univla_style"),
        (["efficiency"], "no ablation has both a finished pretrain run and a checkpoint eval run"),
        (["efficiency", "analysis.ablations=[wo_la]"], "'wo_la' has no place in Fig. 6"),
        (["tables"], "analysis.sweep=NAME"),
        (["tables", "analysis.sweep=nope"], "unknown sweep 'nope'"),
        (["motion-clusters", "analysis.lme=nowhere"], "analysis.lme=nowhere: not an artifact"),
    ],
)
def test_analyze_bad_input_is_a_user_error_before_anything_is_written(tmp_path, args, expected):
    with pytest.raises(UserError, match=re.escape(expected)):
        analyze_command([*args, f"paths.root={tmp_path}", "tracker=none"] if args else [])
    assert list(tmp_path.iterdir()) == []


# --- helpers -------------------------------------------------------------------------------------

def test_spread_windows_cover_every_long_enough_episode_evenly():
    windows = spread_windows(np.array([20, 5, 40, 16]), span=16, n=6)
    assert len(windows) <= 6 and set(windows[:, 0]) == {0, 2, 3}  # episode 1 is shorter than a clip
    assert (windows[:, 1] + 16 <= np.array([20, 5, 40, 16])[windows[:, 0]]).all()
    assert evenly(10, 3).tolist() == [0, 4, 9] and evenly(2, 5).tolist() == [0, 1]


def test_most_moving_start_finds_the_window_where_the_arm_moves():
    ee = np.zeros((30, 2))
    ee[12:20, 0] = np.arange(8) * 2.0  # moves between t = 12 and 19, still elsewhere
    ee[20:, 0] = 14.0
    start, path = most_moving_start(ee, np.arange(8))
    assert 6 <= start <= 12 and path == pytest.approx(14.0)


def test_future_prompt_is_the_pretraining_sequence_up_to_its_future_frame():
    layout = VocabLayout(text_size=16, visual_size=8, action_size=8)
    text, v1, vf = [1, 2, 3], np.array([0, 1, 2, 3]), np.array([4, 5, 6, 7])
    for query in (True, False):
        full = (build_pretrain(text, v1, vf, layout, use_query=True) if query
                else build_multiframe_pretrain(text, [v1, vf], layout)).input_ids.tolist()
        prompt = future_prompt(text, v1, layout, query)
        assert prompt[-1] == layout.boi_id and full[: len(prompt)] == prompt
        assert (layout.motion_query_id in prompt) == query


# --- a tiny hand-made store: recorded episodes and an untrained extractor -------------------------

@pytest.fixture(scope="module")
def lme_store(tmp_path_factory) -> Path:
    """``artifacts/{data,lme}`` with 2 tasks x 2 episodes per split at 32 px and f = 8."""
    root = tmp_path_factory.mktemp("lme_store")
    store = ArtifactStore(root / "artifacts")
    tasks = [get_task("goal", 1), get_task("object", 0)]

    def build_data(work: Path) -> dict:
        video = collect_episodes(tasks, 2, seed=1, image_size=32, progress=False)
        demos = collect_episodes(tasks, 2, seed=split_seed(BENCHMARK["seed"], "demos"), image_size=32,
                                 perturb_prob=BENCHMARK["perturb_prob"], progress=False)
        for episode in video:
            episode.actions = None
        write_dataset(work / "video", video, fps=10, progress=False)
        write_dataset(work / "demos", demos, fps=10, progress=False)
        return {}

    data, _ = store.build("data", "data0", {"benchmark": BENCHMARK}, {}, build_data)

    def build_lme(work: Path) -> dict:
        torch.manual_seed(0)
        model = LatentMotionExtractor(lme_config("smoke", image_size=32, num_frames=8))
        model.save_pretrained(work / MODEL_DIR)
        return {}

    store.build("lme", "lme0", {"lme": {"kind": "vidtwin", "clip_stride": 1}}, {"data": data.key}, build_lme)
    return root


def _analyze(root: Path, *args: str) -> list[str]:
    assert analyze_command([*args, f"paths.root={root}", "tracker=none", "device=cpu"]) == 0
    runs = sorted((root / "runs").glob(f"*-analyze-{args[0][:8]}*/run.json"))
    assert json.loads(runs[-1].read_text())["status"] == "finished"
    return sorted(p.name for p in (root / "analysis" / args[0]).iterdir())


def _nonempty_png(path: Path) -> bool:
    return path.read_bytes()[:4] == b"\x89PNG" and path.stat().st_size > 1000


def test_replaying_a_demo_reproduces_it_and_gives_masks_where_the_arm_is(lme_store):
    demos = LeRobotDataset(lme_store / "artifacts" / "data" / "data0" / "demos")
    masks = replay_arm_masks(demos, [0, 3], BENCHMARK)
    for e, mask in zip([0, 3], masks):
        ee = demos.state(e).round().astype(int)  # (x, y) pixel of the end effector
        assert mask.shape == (demos.episode_lengths[e], 32, 32)
        assert mask[np.arange(len(ee)), ee[:, 1].clip(0, 31), ee[:, 0].clip(0, 31)].mean() > 0.9
    with pytest.raises(RuntimeError, match="does not reproduce"):
        replay_arm_masks(demos, [0], {**BENCHMARK, "perturb_prob": 0.0})


def test_motion_clusters_on_a_tiny_store(lme_store):
    names = _analyze(lme_store, "motion-clusters", "analysis.n_clips=8", "analysis.k=2")
    assert {"motion_clusters.png", "motion_clusters.csv", "motion_cluster_examples.png",
            "motion_clusters.json"} <= set(names)
    summary = json.loads((lme_store / "analysis" / "motion-clusters" / "motion_clusters.json").read_text())
    assert summary["n_clips"] == 8 and sum(summary["cluster_sizes"]) == 8 and 0.5 <= summary["purity"] <= 1.0


def test_cross_recon_and_sm_recon_on_a_tiny_store(lme_store):
    names = _analyze(lme_store, "cross-recon", "analysis.n_demos=3")
    assert {"cross_recon.png", "cross_recon.csv", "cross_recon_demos.csv", "cross_recon.json"} <= set(names)
    out = lme_store / "analysis" / "cross-recon"
    demos = pd.read_csv(out / "cross_recon_demos.csv")
    assert len(demos) == 3
    assert (demos["mask_fraction_1px"] >= demos["mask_fraction"]).all()  # a larger region holds more
    assert (demos["truth_mask_fraction"] > 0.7).all()  # what truly changes is the arm (and what it carries)
    summary = json.loads((out / "cross_recon.json").read_text())["mean"]
    assert summary["n_demos"] == 3
    wins = (demos["mask_fraction"] > demos["shuffled_mean"]).sum()
    assert summary["beats_shuffled"] == pytest.approx(wins / 3) and 0.125 <= summary["sign_test_p"] <= 1
    names = _analyze(lme_store, "sm-recon", "analysis.n_demos=3")
    assert names == ["sm_recon.csv", "sm_recon.png"]
    assert _nonempty_png(lme_store / "analysis" / "sm-recon" / "sm_recon.png")


# --- hand-made run registries and eval artifacts --------------------------------------------------

def _artifact(root: Path, stage: str, key: str, config: dict, inputs: dict, files: dict | None = None) -> None:
    path = root / "artifacts" / stage / key
    path.mkdir(parents=True)
    for name, content in (files or {}).items():
        (path / name).write_text(json.dumps(content))
    write_json_atomic(path / "manifest.json", {"stage": stage, "key": key, "config": config, "inputs": inputs,
                                               "created": "2026-01-01T00:00:00"})


def _run(root: Path, run_id: str, stage: str, ablation: str, key: str, summary: dict, status: str = "finished") -> None:
    path = root / "runs" / run_id
    path.mkdir(parents=True)
    write_json_atomic(path / "run.json", {"run_id": run_id, "stage": stage, "ablation": ablation, "key": key,
                                          "status": status, "started": run_id[:15], "group": "default", "preset": "smoke"})
    write_json_atomic(path / "summary.json", summary)


def test_efficiency_pairs_each_pretrain_with_an_eval_of_its_own_chain(tmp_path):
    speed = {"tokens_per_s": 100.0, "samples_per_s": 2.0, "peak_memory_gb": 1.5}
    _run(tmp_path, "20260101-000000-pre-a", "pretrain", "motion_cot", "P_old", {**speed, "tokens_per_s": 1.0})
    _run(tmp_path, "20260101-000100-pre-b", "pretrain", "motion_cot", "P_new", speed)
    _run(tmp_path, "20260101-000200-pre-c", "pretrain", "univla_style", "P_uni", {**speed, "tokens_per_s": 50.0})
    _run(tmp_path, "20260101-000300-ev-a", "eval", "motion_cot", "E_good", {"success/average": 0.9})
    _run(tmp_path, "20260101-000400-ev-b", "eval", "motion_cot", "E_old_chain", {"success/average": 0.1})
    _run(tmp_path, "20260101-000500-ev-c", "eval", "motion_cot", "E_scripted", {"success/average": 1.0})
    for key in ("P_old", "P_new", "P_uni"):
        _artifact(tmp_path, "pretrain", key, {}, {})
    _artifact(tmp_path, "finetune", "F_new", {}, {"pretrain": "P_new"})
    _artifact(tmp_path, "finetune", "F_old", {}, {"pretrain": "P_old"})
    _artifact(tmp_path, "eval", "E_good", {"eval": {"policy": "checkpoint"}}, {"finetune": "F_new"})
    _artifact(tmp_path, "eval", "E_old_chain", {"eval": {"policy": "checkpoint"}}, {"finetune": "F_old"})
    _artifact(tmp_path, "eval", "E_scripted", {"eval": {"policy": "scripted"}}, {})
    assert analyze_command(["efficiency", f"paths.root={tmp_path}", "tracker=none"]) == 0
    runs = pd.read_csv(tmp_path / "analysis" / "efficiency" / "efficiency_runs.csv")
    assert runs["variant"].tolist() == ["motion_cot"]  # univla_style has a pretrain but no eval
    row = runs.iloc[0]
    assert (row["tokens_per_s"], row["success"], row["eval_run"]) == (100.0, 0.9, "20260101-000300-ev-a")
    assert _nonempty_png(tmp_path / "analysis" / "efficiency" / "efficiency.png")


def test_efficiency_draws_speed_and_memory_from_a_smoke_bench(tmp_path):
    from cowvla.cli import main

    smoke = [*SMOKE, f"paths.root={tmp_path}", "threads=1"]
    assert main(["bench", "train", "--variants", "univla_style,motion_cot", "--stages", "pretrain", "--steps", "2",
                 "--warmup", "1", *smoke]) == 0
    bench = json.loads(next((tmp_path / "runs").glob("*-bench-*/bench_train.json")).read_text())
    _run(tmp_path, "20990101-000000-ev-a", "eval", "motion_cot", "E_ours", {"success/average": 0.8})
    _run(tmp_path, "20990101-000100-ev-b", "eval", "univla_style", "E_world", {"success/average": 0.7})
    _artifact(tmp_path, "eval", "E_ours", {"eval": {"policy": "checkpoint"}}, {})
    _artifact(tmp_path, "eval", "E_world", {"eval": {"policy": "checkpoint"}}, {})
    assert analyze_command(["efficiency", *smoke]) == 0
    runs = pd.read_csv(tmp_path / "analysis" / "efficiency" / "efficiency_runs.csv").set_index("variant")
    measured = {r["variant"]: r for r in bench["rows"]}
    assert sorted(runs.index) == ["motion_cot", "univla_style"]
    for name, success in (("motion_cot", 0.8), ("univla_style", 0.7)):
        assert runs.loc[name, "samples_per_s"] == pytest.approx(measured[name]["samples_per_s"])
        assert runs.loc[name, "peak_mem_gb"] == pytest.approx(measured[name]["step_memory_gb"])  # CPU: working set
        assert runs.loc[name, "success"] == success and runs.loc[name, "source"].startswith("bench ")
    assert _nonempty_png(tmp_path / "analysis" / "efficiency" / "efficiency.png")


def _fake_sweep_results(root: Path, name: str, indices: list[int], overrides: list[str]) -> None:
    """Eval artifacts (summary.json only) where the sweep's runs ``indices`` would put theirs."""
    for i, (point, cfg) in enumerate(run_configs(name, load_sweep(name), overrides)):
        if i not in indices:
            continue
        n_keyframes, chunk = cfg.finetune.n_keyframes, cfg.finetune.chunk_len
        suites = {s: {"successes": (n_keyframes * 3 + chunk + j) % 10, "n": 10} for j, s in enumerate(("spatial", "goal"))}
        _artifact(root, "eval", plan_keys(cfg)["eval"], {}, {}, {"summary.json": {"suites": suites}})


def test_sensitivity_and_tables_read_the_sweeps_finished_runs(tmp_path):
    overrides = [f"paths.root={tmp_path}", "tracker=none", "preset=smoke"]
    spec = load_sweep("n_la_grid")
    n_chunks = len(spec.grid["finetune.chunk_len"])
    cross = [1 * n_chunks + j for j in range(n_chunks)] + [i * n_chunks + 1 for i in range(5)]  # N=2 row, l_a=10 column
    _fake_sweep_results(tmp_path, "n_la_grid", sorted(set(cross)), overrides)
    assert analyze_command(["sensitivity", *overrides]) == 0
    curves = pd.read_csv(tmp_path / "analysis" / "sensitivity" / "sensitivity.csv")
    assert set(curves["panel"]) == {"vs_N", "vs_l_a"} and "Average" in set(curves["suite"])
    assert analyze_command(["tables", "analysis.sweep=n_la_grid", *overrides]) == 0
    table = pd.read_csv(tmp_path / "analysis" / "tables" / "n_la_grid.csv")
    assert len(table) == len(set(cross)) and {"spatial", "goal", "Average"} <= set(table.columns)
    assert (tmp_path / "analysis" / "tables" / "n_la_grid.tex").read_text().startswith(r"\begin{tabular}")
    assert not (tmp_path / "analysis" / "tables" / "n_la_grid_seeds.md").exists()  # one seed a row: no spread


def test_tables_of_a_seeded_sweep_pool_the_seeds_and_write_their_spread(tmp_path):
    overrides = [f"paths.root={tmp_path}", "tracker=none", "preset=smoke"]
    for point, cfg in run_configs("seed_spread", load_sweep("seed_spread"), overrides):
        if cfg.ablation == "wo_la" and cfg.seed == 2:
            continue  # a run not finished yet: its row pools the seeds it has
        successes = {"wo_la": 2, "motion_cot": 4}[cfg.ablation] + cfg.seed
        suites = {s: {"successes": successes, "n": 10} for s in ("spatial", "goal")}
        _artifact(tmp_path, "eval", plan_keys(cfg)["eval"], {}, {}, {"summary.json": {"suites": suites}})
    assert analyze_command(["tables", "analysis.sweep=seed_spread", *overrides]) == 0
    out = tmp_path / "analysis" / "tables"
    pooled = pd.read_csv(out / "seed_spread.csv").set_index("ablation")
    assert pooled.loc["motion_cot", "Average"] == pytest.approx((4 + 5 + 6) / 30)
    spread = pd.read_csv(out / "seed_spread_seeds.csv").set_index("ablation")
    assert spread.loc["motion_cot", "seeds"] == "0,1,2" and spread.loc["wo_la", "seeds"] == "0,1"
    assert spread.loc["motion_cot", "std"] == pytest.approx(0.1)
    assert "| motion_cot | 0: 0.400 (20), 1: 0.500 (20), 2: 0.600 (20) |" in (out / "seed_spread_seeds.md").read_text()


# --- slow tier: one real smoke chain ------------------------------------------------------------

@pytest.fixture(scope="module")
def smoke_root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("smoke_chain")
    result = run_cli("train", *SMOKE, "+ablation=motion_cot", f"paths.root={root}", timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return root


def _cli_analyze(root: Path, what: str, *overrides: str) -> Path:
    result = run_cli("analyze", what, f"paths.root={root}", "tracker=none", "device=cpu", *overrides, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    out = root / "analysis" / what
    assert str(out) in result.stdout  # the files written are printed
    return out


@pytest.mark.slow
@pytest.mark.parametrize(
    "what, overrides, files",
    [
        ("motion-clusters", ["analysis.n_clips=24", "analysis.k=2"], ["motion_clusters", "motion_cluster_examples"]),
        ("cross-recon", ["analysis.n_demos=6"], ["cross_recon"]),
        ("sm-recon", [], ["sm_recon"]),
        ("future-frames", [], ["future_frames"]),
        ("efficiency", ["analysis.ablations=[motion_cot]"], ["efficiency"]),
    ],
)
def test_every_analysis_runs_on_the_smoke_chain(smoke_root, what, overrides, files):
    out = _cli_analyze(smoke_root, what, *overrides)
    for stem in files:
        assert _nonempty_png(out / f"{stem}.png")
        assert len(pd.read_csv(out / f"{stem}.csv")) > 0
