"""The stage scheduler: independent stages side by side, each with its share of the cores, the
same artifact keys as the serial pipeline, and a failing stage that stops its siblings cleanly."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import pytest

from cowvla.config.compose import compose
from cowvla.stages.pipeline import concurrent, plan_keys, store_for
from cowvla.stages.registry import STAGES
from cowvla.stages.scheduler import _reusable, plan_tasks, split_threads
from tests.conftest import SMOKE, run_cli

MOTION_COT = [*SMOKE, "+ablation=motion_cot"]
# Long enough that VQ and the extractor are seen running at the same time (run records have 1 s resolution).
LONGER = ["tokenizer.vq.optim.steps=150", "lme.optim.steps=60"]


@pytest.mark.parametrize("total,n", [(1, 1), (2, 1), (2, 2), (2, 3), (5, 2), (16, 6), (3, 7)])
def test_thread_split_never_gives_a_stage_zero_threads(total, n):
    shares = split_threads(total, n)
    assert len(shares) == n and min(shares) >= 1
    assert sum(shares) == max(total, n)
    assert max(shares) - min(shares) <= 1


def test_merged_graph_builds_shared_stages_once_and_caches_with_their_consumer(tmp_path):
    cfg = compose([*MOTION_COT, f"paths.root={tmp_path}"])
    baseline = compose([*MOTION_COT, f"paths.root={tmp_path}", "eval.policy=state_bc", "eval.n_videos=0"])
    tasks, idents = plan_tasks([(cfg, "eval"), (baseline, "eval")])
    by_node = {}
    for task in tasks:
        by_node.setdefault(task.node, []).append(task)
    assert len(by_node["data"]) == 1  # both jobs read the same data: one task
    assert len(by_node["eval"]) == 2 and len(by_node["state_bc"]) == 1
    # The latents caches are built by the child that trains on them (their random stream goes on).
    assert "latents/pretrain" not in by_node and "latents/finetune" not in by_node
    assert [node for node, _ in by_node["pretrain"][0].absorbed] == ["latents/pretrain"]
    assert [node for node, _ in by_node["finetune"][0].absorbed] == ["latents/finetune"]
    data = by_node["data"][0].ident
    for node in ("vq", "fast", "lme", "state_bc"):
        assert by_node[node][0].needs == {data}, node
    # A task starts only after every task it needs, in the order given.
    order = {task.ident: i for i, task in enumerate(tasks)}
    assert all(order[need] < order[task.ident] for task in tasks for need in task.needs)
    assert idents[0] == {node: (node.split("/")[0], key) for node, key in plan_keys(cfg).items()}


def test_concurrency_is_for_one_cpu_process_with_cores_to_share(tmp_path, monkeypatch):
    on = [*SMOKE, f"paths.root={tmp_path}", "perf.concurrent_stages=true"]
    assert concurrent(compose([*on, "threads=2"]))
    assert not concurrent(compose([*on, "threads=1"]))  # nothing to split
    assert not concurrent(compose([*SMOKE, f"paths.root={tmp_path}", "threads=2"]))  # off by default
    monkeypatch.setenv("WORLD_SIZE", "2")
    assert not concurrent(compose([*on, "threads=2"]))  # torchrun's ranks build stages together


def _runs(root: Path) -> dict[str, list[dict]]:
    runs: dict[str, list[dict]] = {}
    for record in sorted(root.glob("runs/**/run.json")):
        info = json.loads(record.read_text())
        runs.setdefault(info["stage"], []).append(info)
    return runs


def _window(info: dict) -> tuple[datetime, datetime]:
    return datetime.fromisoformat(info["started"]), datetime.fromisoformat(info["finished"])


@pytest.mark.slow
def test_independent_stages_run_side_by_side_with_the_serial_keys(tmp_path):
    args = [*MOTION_COT, *LONGER, "threads=2", "perf.concurrent_stages=true", "reference.rows=[state_bc]",
            f"paths.root={tmp_path}"]
    result = run_cli("train", *args)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "[start ] vq" in result.stdout and "[start ] lme" in result.stdout
    runs = _runs(tmp_path)
    (vq_start, vq_end), (lme_start, lme_end) = _window(runs["vq"][0]), _window(runs["lme"][0])
    assert (min(vq_end, lme_end) - max(vq_start, lme_start)).total_seconds() >= 2, (runs["vq"], runs["lme"])
    assert runs["vq"][0]["config"]["threads"] == 1 and runs["lme"][0]["config"]["threads"] == 1  # 2 split in 2
    # Built once each, with the keys the serial pipeline plans for the chain and every baseline row.
    cfg = compose(args)
    jobs = [cfg] + [compose([*args, f"eval.policy={p}", "eval.n_videos=0"]) for p in ("scripted", "expert_chunks",
                                                                                    "random", "state_bc")]
    planned = {(STAGES[node].name, key) for job in jobs for node, key in plan_keys(job).items()}
    assert {(a.stage, a.key) for a in store_for(cfg).artifacts()} == planned
    assert sorted((stage, info["key"]) for stage, infos in runs.items() for info in infos) == sorted(planned)
    for row in ("scripted", "expert_chunks", "random", "state_bc"):
        assert row in result.stdout


@pytest.mark.slow
def test_a_failing_stage_stops_its_siblings_with_one_line_and_nothing_half_written(tmp_path):
    # The extractor's loss overflows at once; VQ, beside it, is long enough to be stopped mid-training.
    result = run_cli("train", *MOTION_COT, "threads=2", "perf.concurrent_stages=true", "tokenizer.vq.optim.steps=5000",
                     "lme.optim.steps=50", "lme.optim.lr=1e30", f"paths.root={tmp_path}")
    assert result.returncode == 1, result.stderr[-3000:]
    errors = [line for line in result.stderr.splitlines() if line.startswith("cowvla train: error:")]
    assert len(errors) == 1 and "loss" in errors[0].lower(), result.stderr[-3000:]
    cfg = compose([*MOTION_COT, f"paths.root={tmp_path}"])
    store = store_for(cfg)
    assert store.get("vq", plan_keys(cfg)["vq"]) is None and store.get("lme", plan_keys(cfg)["lme"]) is None
    assert all(not artifact.problems() for artifact in store.artifacts())  # only finished artifacts (data, fast)
    assert "Traceback" not in result.stderr


def test_forcing_a_cache_rebuilds_it_in_its_consumers_child(tmp_path):
    plain = compose([*MOTION_COT, f"paths.root={tmp_path}"])
    forced = compose([*MOTION_COT, f"paths.root={tmp_path}", "stages.force=[latents]"])
    (task,) = [t for t in plan_tasks([(plain, "eval")])[0] if t.node == "pretrain"]
    store = store_for(plain)
    store.build("pretrain", task.ident[1], {}, {}, lambda work: (work / "weights").write_bytes(b"0") or {})
    assert _reusable(store, task)
    (forced_task,) = [t for t in plan_tasks([(forced, "eval")])[0] if t.node == "pretrain"]
    assert forced_task.ident == task.ident
    assert not _reusable(store, forced_task)  # pretrain is not forced, the latents it goes on from are
