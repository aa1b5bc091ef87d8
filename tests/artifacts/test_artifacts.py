"""Content-addressed artifacts: keys, reuse, atomic creation, locking, checksums."""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path

import pytest

from cowvla.artifacts import MANIFEST, ArtifactStore, artifact_key
from cowvla.errors import UserError


def test_key_changes_with_config_inputs_and_version_only():
    base = artifact_key("vq", {"lr": 1e-3, "steps": 5}, {"data": "abc"}, 1)
    assert base == artifact_key("vq", {"steps": 5, "lr": 1e-3}, {"data": "abc"}, 1)  # order-free
    assert base != artifact_key("vq", {"lr": 2e-3, "steps": 5}, {"data": "abc"}, 1)
    assert base != artifact_key("vq", {"lr": 1e-3, "steps": 5}, {"data": "abd"}, 1)
    assert base != artifact_key("fast", {"lr": 1e-3, "steps": 5}, {"data": "abc"}, 1)
    assert base != artifact_key("vq", {"lr": 1e-3, "steps": 5}, {"data": "abc"}, 2)


def test_build_then_reuse_and_manifest(tmp_path: Path):
    store = ArtifactStore(tmp_path)
    calls = []

    def builder(work: Path) -> dict:
        calls.append(work)
        (work / "weights.bin").write_bytes(b"123")
        (work / "checkpoints").mkdir()
        (work / "checkpoints" / "last.pt").write_bytes(b"scratch")
        return {"psnr": 30.0}

    art, built = store.build("vq", "k1", {"lr": 1}, {"data": "d"}, builder, version=3)
    assert built and len(calls) == 1
    manifest = art.manifest
    assert manifest["stage"] == "vq" and manifest["key"] == "k1" and manifest["metrics"] == {"psnr": 30.0}
    assert art.version == 3
    assert list(manifest["files"]) == ["weights.bin"]  # training scratch is not part of the artifact
    assert not (art.path / "checkpoints").exists()
    assert manifest["sizes"] == {"weights.bin": 3}
    assert art.problems(full=True) == []
    again, built_again = store.build("vq", "k1", {"lr": 1}, {"data": "d"}, builder)
    assert not built_again and again.path == art.path and len(calls) == 1


def _built(tmp_path: Path) -> tuple[ArtifactStore, Path, list]:
    store, calls = ArtifactStore(tmp_path), []

    def builder(work: Path) -> dict:
        calls.append(work)
        (work / "model").mkdir()
        (work / "model" / "weights.bin").write_bytes(b"0123456789")
        return {}

    store.build("vq", "k1", {}, {}, builder)
    return store, tmp_path / "vq" / "k1", calls


DAMAGE = {  # how an artifact gets damaged -> what the one-line report says
    "truncated": (lambda a: (a / "model" / "weights.bin").write_bytes(b"01234"),
                  "model/weights.bin: 5 bytes; the manifest records 10"),
    "deleted": (lambda a: (a / "model" / "weights.bin").unlink(), "model/weights.bin: missing"),
    "manifest garbled": (lambda a: (a / MANIFEST).write_text('{"files": {"mod'), "manifest.json: unreadable"),
    "manifest emptied": (lambda a: (a / MANIFEST).write_text("[]"), "manifest.json: has no 'files' table"),
    "manifest deleted": (lambda a: (a / MANIFEST).unlink(), "manifest.json: missing"),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_reusing_a_damaged_artifact_is_an_error_naming_the_file(tmp_path: Path, damage):
    store, path, calls = _built(tmp_path)
    DAMAGE[damage][0](path)
    with pytest.raises(UserError) as error:
        store.build("vq", "k1", {}, {}, lambda work: calls.append(work) or {})
    message = str(error.value)
    assert "\n" not in message and DAMAGE[damage][1] in message and "stages.force=[vq]" in message
    assert len(calls) == 1  # not rebuilt, not used


def test_same_size_edit_is_caught_by_full_verification_only(tmp_path: Path):
    store, path, calls = _built(tmp_path)
    (path / "model" / "weights.bin").write_bytes(b"9876543210")
    assert store.build("vq", "k1", {}, {}, lambda work: {})[1] is False  # the cheap check passes
    with pytest.raises(UserError, match="weights.bin: checksum differs"):
        store.build("vq", "k1", {}, {}, lambda work: {}, verify="full")


def test_damaged_artifact_is_rebuilt_with_one_warning_when_asked(tmp_path: Path):
    store, path, calls = _built(tmp_path)
    (path / "model" / "weights.bin").write_bytes(b"01")
    warnings = []
    def rebuild(work):
        (work / "fresh.bin").write_bytes(b"ok")
        return {}
    artifact, built = store.build("vq", "k1", {}, {}, rebuild, on_damage="rebuild", warn=warnings.append)
    assert built and artifact.problems(full=True) == [] and list(artifact.manifest["files"]) == ["fresh.bin"]
    assert len(warnings) == 1 and "weights.bin: 2 bytes" in warnings[0] and "rebuilding" in warnings[0]


def test_store_lists_artifacts_not_builds_in_progress(tmp_path: Path):
    store, path, _ = _built(tmp_path)
    store.work_path("vq", "k2").mkdir()  # a build in progress is not an artifact
    assert [(a.stage, a.key) for a in store.artifacts()] == [("vq", "k1")] == [(a.stage, a.key) for a in store.artifacts("vq")]
    (path / MANIFEST).unlink()  # a folder that lost its manifest is still listed, as damaged
    assert [a.problems() for a in store.artifacts()] == [[f"{path / MANIFEST}: missing"]]


def test_failed_build_leaves_no_artifact(tmp_path: Path):
    store = ArtifactStore(tmp_path)

    def broken(work: Path) -> dict:
        (work / "half.bin").write_bytes(b"x")
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        store.build("vq", "k2", {}, {}, broken)
    assert store.get("vq", "k2") is None
    assert not (tmp_path / "vq" / "k2").exists()


def test_force_rebuilds(tmp_path: Path):
    store = ArtifactStore(tmp_path)
    counter = []

    def builder(work: Path) -> dict:
        counter.append(1)
        (work / "f").write_text(str(len(counter)))
        return {}

    store.build("fast", "k", {}, {}, builder)
    art, built = store.build("fast", "k", {}, {}, builder, force=True)
    assert built and (art.path / "f").read_text() == "2"


def _slow_build(root: str, log: str) -> None:
    def builder(work: Path) -> dict:
        with open(log, "a") as f:
            f.write("built\n")
        time.sleep(0.5)
        (work / "out").write_text("x")
        return {}

    ArtifactStore(root).build("data", "same", {}, {}, builder)


def test_two_processes_never_build_the_same_artifact(tmp_path: Path):
    log = tmp_path / "log.txt"
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_slow_build, args=(str(tmp_path / "store"), str(log))) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(timeout=30)
        assert p.exitcode == 0
    assert log.read_text().count("built") == 1
    assert (tmp_path / "store" / "data" / "same" / MANIFEST).is_file()


def test_verify_lists_artifacts_of_another_stage_version_as_stale(tmp_path: Path, capsys):
    from cowvla.commands import artifacts
    from cowvla.stages.registry import STAGES

    store = ArtifactStore(tmp_path / "artifacts")
    current = STAGES["vq"].version
    store.build("vq", "now", {}, {}, lambda work: (work / "f").write_text("x") and {}, version=current)
    store.build("vq", "old", {}, {}, lambda work: (work / "f").write_text("x") and {}, version=current - 1)
    store.build("vq", "unrecorded", {}, {}, lambda work: (work / "f").write_text("x") and {})

    assert artifacts.run(["verify", f"paths.root={tmp_path}"]) == 0  # stale is not damage
    lines = dict(line.split("  ", 1) for line in capsys.readouterr().out.splitlines()[:-1])
    assert lines["vq/now"] == "ok"
    assert lines["vq/old"].startswith(f"stale    built by vq version {current - 1}; this checkout's is {current}")
    assert lines["vq/unrecorded"].startswith("stale    built by vq an unrecorded version")
