"""Content-addressed stage artifacts: one directory per (stage, key), built once.

The key hashes exactly what changes a stage's output: its config slice, its inputs' keys and the
version of the stage's code (bumped when what the stage computes changes, so a checkout never
reuses an artifact its own code would not build). A built artifact holds ``manifest.json``
(stage, version, key, config slice, inputs, files with sha256 checksums and sizes, metrics).
It is built in ``<stage>/.work-<key>`` and renamed into place only when complete, under an
exclusive file lock, so two processes never build it twice and nothing half-written is ever
taken for an artifact. The work directory survives a crash:
training checkpoints inside it let a rerun resume.

Reusing an artifact checks it first (:meth:`Artifact.problems`): the manifest parses and every
listed file is there with its recorded size; ``full`` also compares checksums. A damaged
artifact is never handed out as if it were intact.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cowvla.errors import UserError

MANIFEST = "manifest.json"
KEY_LENGTH = 16
VERIFY_LEVELS = ("size", "full")  # what reuse checks: sizes (cheap) or also every checksum
DAMAGE_POLICIES = ("error", "rebuild")  # what reuse does with a damaged artifact


def canonical_json(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def artifact_key(stage: str, config_slice: dict, input_keys: dict[str, str], version: int) -> str:
    """Hash of the stage name, the version of its code, its config slice and its inputs' keys."""
    payload = canonical_json({"stage": stage, "version": version, "config": config_slice, "inputs": input_keys})
    return hashlib.sha256(payload.encode()).hexdigest()[:KEY_LENGTH]


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


WORK_PREFIX = ".work-"


def finished_path(path: str | os.PathLike) -> Path:
    """Where a file written in an artifact's work directory lives once the artifact is in place."""
    return Path(*(part.removeprefix(WORK_PREFIX) for part in Path(path).parts))


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON through a temporary file and rename, so readers never see half a file."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=str))
    except OSError:
        tmp.unlink(missing_ok=True)  # a full disk leaves no stray temporary file
        raise
    os.replace(tmp, path)


@dataclass(frozen=True)
class Artifact:
    stage: str
    key: str
    path: Path

    @property
    def manifest(self) -> dict:
        return json.loads((self.path / MANIFEST).read_text())

    def problems(self, full: bool = False) -> list[str]:
        """One line per thing wrong with this artifact on disk, each naming the file; empty when intact.

        Always: the manifest parses and every listed file exists with its recorded size (cheap).
        ``full`` also recomputes every checksum (reads every byte).
        """
        manifest_path = self.path / MANIFEST
        try:
            manifest = json.loads(manifest_path.read_text())
        except FileNotFoundError:
            return [f"{manifest_path}: missing"]
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            return [f"{manifest_path}: unreadable ({type(exc).__name__}: {exc})"]
        if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), dict):
            return [f"{manifest_path}: has no 'files' table; expected the manifest cowvla writes"]
        sizes = manifest.get("sizes", {})  # absent in manifests written before sizes were recorded
        found = []
        for name, digest in manifest["files"].items():
            path = self.path / name
            if not path.is_file():
                found.append(f"{path}: missing")
            elif name in sizes and path.stat().st_size != sizes[name]:
                found.append(f"{path}: {path.stat().st_size} bytes; the manifest records {sizes[name]}")
            elif full and file_sha256(path) != digest:
                found.append(f"{path}: checksum differs from the manifest (the file changed after it was built)")
        return found

    @property
    def metrics(self) -> dict:
        return self.manifest.get("metrics", {})

    @property
    def version(self) -> int | None:
        """The stage version that built it; None for an artifact built before versions were recorded."""
        return self.manifest.get("version")

    def input(self, stage: str) -> "Artifact":
        """The ``stage`` artifact this one was built from: its manifest's key, in the same store.

        Artifacts name their inputs by key, never by path, so a moved store still resolves.
        """
        key = self.manifest.get("inputs", {}).get(stage)
        if key is None:
            raise UserError(f"{self.path}: has no {stage} input; its inputs are {sorted(self.manifest.get('inputs', {}))}")
        store = ArtifactStore(self.path.parent.parent)  # <store>/<stage>/<key>
        found = store.get(stage, key)
        if found is None:
            raise UserError(f"{self.path}: its {stage} artifact {store.path(stage, key)} is missing")
        damage = found.problems()
        if damage:
            raise UserError(f"{self.path}: its {stage} artifact is damaged: {damage[0]}")
        return found

    @classmethod
    def at(cls, path: str | os.PathLike, stage: str, key_name: str) -> "Artifact":
        """The finished artifact in folder ``path``, checked to be of ``stage`` (``key_name`` is the override)."""
        path = Path(path)
        manifest = path / MANIFEST
        if not manifest.is_file():
            raise UserError(f"{key_name}={path}: not an artifact (no {MANIFEST}); "
                            f"expected a {stage} artifact folder like artifacts/{stage}/<key>")
        artifact = cls(stage, path.name, path)
        damage = artifact.problems()
        if damage:
            raise UserError(f"{key_name}={path}: damaged artifact: {damage[0]}")
        found = artifact.manifest.get("stage")
        if found != stage:
            raise UserError(f"{key_name}={path}: a {found!r} artifact; expected a {stage} artifact")
        return artifact


class ArtifactStore:
    """Artifacts under ``root/<stage>/<key>``."""

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)

    def path(self, stage: str, key: str) -> Path:
        return self.root / stage / key

    def work_path(self, stage: str, key: str) -> Path:
        return self.root / stage / f"{WORK_PREFIX}{key}"

    def get(self, stage: str, key: str) -> Artifact | None:
        path = self.path(stage, key)
        return Artifact(stage, key, path) if (path / MANIFEST).is_file() else None

    @contextmanager
    def _lock(self, stage: str, key: str) -> Iterator[None]:
        lock_path = self.root / stage / f".{key}.lock"
        lock_path.parent.mkdir(parents=True, exist_ok=True)
        with open(lock_path, "w") as handle:
            fcntl.flock(handle, fcntl.LOCK_EX)  # blocks while another process builds it
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)

    def build(
        self,
        stage: str,
        key: str,
        config_slice: dict,
        inputs: dict[str, str],
        builder: Callable[[Path], dict],
        force: bool = False,
        verify: str = "size",
        on_damage: str = "error",
        warn: Callable[[str], None] = print,
        version: int | None = None,
    ) -> tuple[Artifact, bool]:
        """Return ``(artifact, built)``: reuse a finished, intact artifact, or run ``builder(work_dir)``.

        ``builder`` writes its files into the work directory and returns the metrics dict.
        ``force`` rebuilds from scratch (the old artifact and any checkpoints are removed).
        A reused artifact is checked first (``verify``: ``size`` or ``full``, see
        :meth:`Artifact.problems`); a damaged one raises a UserError naming the file
        (``on_damage=error``) or is removed and rebuilt with one ``warn`` line (``rebuild``).
        ``version``, the stage version the key was computed with, is recorded in the manifest.
        """
        with self._lock(stage, key):
            final, work = self.path(stage, key), self.work_path(stage, key)
            if force:
                shutil.rmtree(final, ignore_errors=True)
                shutil.rmtree(work, ignore_errors=True)
            if final.is_dir():
                existing = Artifact(stage, key, final)
                damage = existing.problems(full=verify == "full")
                if not damage:
                    return existing, False
                if on_damage == "error":
                    raise UserError(f"damaged {stage} artifact: {damage[0]}; rebuild it with stages.force=[{stage}]"
                                    + (f" ({len(damage) - 1} more problem(s))" if len(damage) > 1 else ""))
                warn(f"[damaged] {stage} {key}: {damage[0]}; rebuilding it (artifacts.on_damage=rebuild)")
                shutil.rmtree(final)
            work.mkdir(parents=True, exist_ok=True)
            started = time.time()
            metrics = builder(work)
            kept = [p for p in sorted(work.rglob("*")) if p.is_file() and not _is_scratch(p.relative_to(work))]
            files = {str(p.relative_to(work)): file_sha256(p) for p in kept}
            sizes = {str(p.relative_to(work)): p.stat().st_size for p in kept}
            _remove_scratch(work)
            write_json_atomic(
                work / MANIFEST,
                {
                    "stage": stage,
                    "version": version,
                    "key": key,
                    "config": config_slice,
                    "inputs": inputs,
                    "files": files,
                    "sizes": sizes,
                    "metrics": metrics,
                    "build_seconds": round(time.time() - started, 3),
                    "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
                },
            )
            os.replace(work, final)
            return Artifact(stage, key, final), True

    def artifacts(self, stage: str | None = None) -> list[Artifact]:
        """Every artifact folder, of one stage or all, sorted; builds in progress (``.work-*``) are not.

        A folder that lost its manifest is listed too: :meth:`Artifact.problems` reports it.
        """
        stage_dirs = [self.root / stage] if stage else sorted(p for p in self.root.glob("*") if p.is_dir())
        return [Artifact(d.name, p.name, p) for d in stage_dirs for p in sorted(d.glob("*"))
                if p.is_dir() and not p.name.startswith(".")]


SCRATCH_DIR = "checkpoints"  # resumable training state; dropped once the artifact is complete


def _is_scratch(rel: Path) -> bool:
    return rel.parts[0] == SCRATCH_DIR


def _remove_scratch(work: Path) -> None:
    shutil.rmtree(work / SCRATCH_DIR, ignore_errors=True)
