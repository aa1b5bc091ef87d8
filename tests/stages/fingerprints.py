"""What each stage computes, as a small summary of its artifact's files, recorded beside the version
that computed it, so a change of a stage's output under an unchanged ``VERSION`` is caught.

A stage's fingerprint summarises every file its manifest lists: each tensor and array by shape,
mean and standard deviation, each table column by its numbers' mean and spread (or its bytes'
length), each JSON value as it is. Summaries are compared with a relative tolerance, because the
same code on another CPU or thread count rounds differently (about 1e-5 after a few smoke steps)
while a change of what a stage computes moves them far more. Timings are left out.

Regenerate the record after bumping a stage's ``VERSION`` (the slow tier checks it):

    python -m tests.stages.fingerprints --write
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from safetensors.numpy import load_file

from cowvla.artifacts import Artifact
from cowvla.config.compose import compose
from cowvla.stages.pipeline import run_pipeline
from cowvla.stages.registry import STAGES
from tests.conftest import SMOKE

RECORD = Path(__file__).with_name("stage_fingerprints.json")
REL_TOL, ABS_TOL = 1e-3, 1e-6
VOLATILE = re.compile(r"seconds|per_s|created|elapsed|memory_gb")  # keys that measure the machine, not the stage

# The smoke builds that reach every stage and every implementation behind one: (overrides, target,
# {node: fingerprint name}).
BUILDS: list[tuple[list[str], str, dict[str, str]]] = [
    (["+ablation=motion_cot"], "eval",
     {n: n for n in ("data", "vq", "fast", "lme", "latents/pretrain", "pretrain", "latents/finetune", "finetune", "eval")}),
    (["+ablation=motion_cot"], "state_bc", {"state_bc": "state_bc"}),
    (["+ablation=motion_cot"], "pixel_bc", {"pixel_bc": "pixel_bc"}),
    (["+ablation=lapa_style"], "lam", {"lam": "lam/lapa"}),
    (["+ablation=villa_x_style"], "lam", {"lam": "lam/villa_x"}),
    (["+ablation=wan_latent"], "lme", {"lme": "lme/wan"}),
]
OVERRIDES = [*SMOKE, "threads=1", "eval.episodes_per_task=1", "eval.n_videos=0"]


def _array(values: np.ndarray) -> list:
    values = np.asarray(values)
    flat = values.astype(np.float64).ravel()
    return [list(values.shape), float(flat.mean()) if flat.size else 0.0, float(flat.std()) if flat.size else 0.0]


def _json(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json(v) for k, v in value.items() if not VOLATILE.search(str(k))}
    if isinstance(value, list):
        return [_json(v) for v in value]
    return value


def _table(path: Path) -> dict:
    table = pq.read_table(path)
    columns = {}
    for name in table.column_names:
        if VOLATILE.search(name):
            continue
        column = table.column(name).combine_chunks()
        while pa.types.is_list(column.type) or pa.types.is_large_list(column.type) or pa.types.is_fixed_size_list(column.type):
            column = pc.list_flatten(column)  # list<...> columns: their values
        if pa.types.is_integer(column.type) or pa.types.is_floating(column.type) or pa.types.is_boolean(column.type):
            columns[name] = _array(column.to_numpy(zero_copy_only=False))
        else:  # strings, bytes (encoded images), structs: how many, and how long in all
            columns[name] = [len(column), sum(len(str(v)) for v in column.to_pylist())]
    return columns


def summarize(path: Path) -> Any:
    """A file's fingerprint: numbers that move when what was written moves."""
    suffix = path.suffix
    if suffix == ".safetensors":
        return {name: _array(t) for name, t in sorted(load_file(path).items())}
    if suffix == ".npy":
        return _array(np.load(path))
    if suffix == ".npz":
        with np.load(path) as archive:
            return {name: _array(archive[name]) for name in sorted(archive.files)}
    if suffix == ".parquet":
        return _table(path)
    if suffix == ".json":
        return _json(json.loads(path.read_text()))
    if suffix == ".csv":
        frame = pd.read_csv(path)
        return {name: _array(frame[name].to_numpy()) if pd.api.types.is_numeric_dtype(frame[name])
                else frame[name].astype(str).tolist() for name in frame.columns if not VOLATILE.search(name)}
    return {"bytes": path.stat().st_size}


def fingerprint(artifact: Artifact) -> dict:
    return {name: summarize(artifact.path / name) for name in sorted(artifact.manifest["files"])}


def differences(recorded: Any, found: Any, where: str = "") -> list[str]:
    """Where ``found`` departs from ``recorded`` beyond rounding, one line each."""
    if isinstance(recorded, dict) and isinstance(found, dict):
        if set(recorded) != set(found):
            return [f"{where}: keys {sorted(set(recorded) ^ set(found))} added or removed"]
        return [line for k in recorded for line in differences(recorded[k], found[k], f"{where}/{k}")]
    if isinstance(recorded, list) and isinstance(found, list):
        if len(recorded) != len(found):
            return [f"{where}: {len(recorded)} values recorded, {len(found)} found"]
        return [line for i, (r, f) in enumerate(zip(recorded, found)) for line in differences(r, f, f"{where}[{i}]")]
    numbers = (int, float)
    if isinstance(recorded, numbers) and isinstance(found, numbers) and not isinstance(recorded, bool):
        if math.isclose(recorded, found, rel_tol=REL_TOL, abs_tol=ABS_TOL) or math.isnan(recorded) and math.isnan(found):
            return []
    elif recorded == found:
        return []
    return [f"{where}: recorded {recorded!r}, found {found!r}"]


def build_all(root: Path) -> dict[str, dict]:
    """Build every smoke stage under ``root``: fingerprint name -> {version, files}."""
    found: dict[str, dict] = {}
    for overrides, target, names in BUILDS:
        outcomes = run_pipeline(compose([*OVERRIDES, f"paths.root={root}", *overrides]), target=target, log=lambda line: None)
        for node, name in names.items():
            found[name] = {"version": STAGES[node].version, "files": fingerprint(outcomes[node].artifact)}
    return found


def verdicts(recorded: dict[str, dict], found: dict[str, dict]) -> list[str]:
    """One line per stage whose output or version departs from the record, saying what to do."""
    lines = []
    for name in sorted(set(recorded) | set(found)):
        if name not in recorded or name not in found:
            lines.append(f"{name}: {'not recorded' if name in found else 'recorded but not built'}; "
                         f"regenerate with python -m tests.stages.fingerprints --write")
            continue
        old, new = recorded[name], found[name]
        if old["version"] != new["version"]:
            lines.append(f"{name}: VERSION {old['version']} -> {new['version']}; regenerate the record with "
                         "python -m tests.stages.fingerprints --write")
            continue
        changed = differences(old["files"], new["files"], name)
        if changed:
            module = name.split("/")[0].replace("state_bc", "reference_bc").replace("pixel_bc", "reference_bc")
            lines.append(f"{name}: its output changed but its VERSION ({old['version']}) did not: bump VERSION in "
                         f"cowvla/stages/{module}.py, then regenerate the record ({len(changed)} difference(s), "
                         f"first {changed[0]})")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help=f"rewrite {RECORD.name} from a fresh build")
    args = parser.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory(prefix="cowvla-fingerprints-") as root:
        found = build_all(Path(root))
    if args.write:
        RECORD.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
        print(f"wrote {RECORD} ({len(found)} stages)")
        return 0
    lines = verdicts(json.loads(RECORD.read_text()), found)
    print("\n".join(lines) or "every stage matches its record")
    return 1 if lines else 0


if __name__ == "__main__":
    sys.exit(main())
