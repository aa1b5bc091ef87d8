"""Stage versions: an artifact is reused only by code that computes what it holds.

Every stage's smoke output is recorded with its ``VERSION`` (tests/stages/stage_fingerprints.json);
an output that changes while the version stays is caught, a bumped version changes the key.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from cowvla.config.compose import compose
from cowvla.stages import fast
from cowvla.stages.pipeline import plan_keys, run_pipeline
from cowvla.stages.registry import STAGES
from tests.stages import fingerprints

RECORD = json.loads(fingerprints.RECORD.read_text())


def _build_fast(root: Path) -> dict[str, dict]:
    cfg = compose([*fingerprints.OVERRIDES, f"paths.root={root}", "+ablation=motion_cot"])
    outcomes = run_pipeline(cfg, target="fast", log=lambda line: None)
    return {node: {"version": STAGES[node].version, "files": fingerprints.fingerprint(outcomes[node].artifact)}
            for node in ("data", "fast")}


def test_every_stage_and_implementation_is_recorded():
    assert set(RECORD) == {name for _, _, names in fingerprints.BUILDS for name in names.values()}
    assert {node for _, _, names in fingerprints.BUILDS for node in names} == set(STAGES)  # every node of the graph


def test_a_changed_output_under_an_unchanged_version_is_caught(tmp_path: Path, monkeypatch):
    recorded = {name: RECORD[name] for name in ("data", "fast")}
    assert fingerprints.verdicts(recorded, _build_fast(tmp_path / "as_is")) == []

    # What the stage computes changes (each chunk's actions in reverse order); its config does not.
    chunks = fast.chunks_at_every_step
    monkeypatch.setattr(fast, "chunks_at_every_step", lambda demos, chunk_len: chunks(demos, chunk_len)[:, ::-1])
    changed = _build_fast(tmp_path / "changed")
    [line] = fingerprints.verdicts(recorded, changed)
    assert line.startswith("fast: its output changed but its VERSION (1) did not: bump VERSION in cowvla/stages/fast.py")

    # With the version bumped the record is what is out of date, and the key is a new one.
    before = plan_keys(compose([*fingerprints.OVERRIDES, f"paths.root={tmp_path}"]), target="fast")
    monkeypatch.setitem(STAGES, "fast", dataclasses.replace(STAGES["fast"], version=STAGES["fast"].version + 1))
    after = plan_keys(compose([*fingerprints.OVERRIDES, f"paths.root={tmp_path}"]), target="fast")
    assert before["data"] == after["data"] and before["fast"] != after["fast"]
    [line] = fingerprints.verdicts(recorded, {**changed, "fast": {**changed["fast"], "version": 2}})
    assert line.startswith("fast: VERSION 1 -> 2; regenerate the record")


@pytest.mark.slow
def test_every_stage_computes_what_its_version_recorded(tmp_path: Path):
    assert fingerprints.verdicts(RECORD, fingerprints.build_all(tmp_path)) == []
