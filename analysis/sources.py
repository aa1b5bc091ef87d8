"""Finding what an analysis reads: the latest artifact of a stage, the latest finished run of a
stage per ablation, and a chain's lineage (eval → finetune → pretrain). An artifact's own inputs
resolve through `cowvla.artifacts.Artifact.input`.

Everything here raises `cowvla.errors.UserError` with one line naming what is missing and how
to make it, so ``cowvla analyze`` on an empty ``paths.root`` exits 2 and writes nothing.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig

from .base import Found
from cowvla.artifacts import MANIFEST, Artifact, ArtifactStore
from cowvla.errors import UserError
from cowvla.stages.pipeline import runs_root, store_for
from cowvla.config.sweeps import load_sweep, results_table
from cowvla.tracking.registry import load_runs


def artifacts(store: ArtifactStore, stage: str) -> list[Artifact]:
    """Finished artifacts of ``stage``, oldest first (by manifest time, then file time)."""
    found = []
    for manifest in (store.root / stage).glob(f"*/{MANIFEST}"):
        created = json.loads(manifest.read_text()).get("created", "")
        found.append((created, manifest.stat().st_mtime_ns, Artifact(stage, manifest.parent.name, manifest.parent)))
    return [a for *_, a in sorted(found, key=lambda x: x[:2])]


def extractor_kind(lme: Artifact) -> str:
    return lme.manifest["config"]["lme"]["kind"]


def vidtwin_lme(cfg: DictConfig) -> Artifact:
    """``analysis.lme`` when given, else the latest VidTwin lme artifact under ``paths.root``.

    The Wan 2.1 VAE has one latent, not a structure/motion pair, so its artifacts are skipped.
    """
    if cfg.analysis.lme is not None:
        lme = Artifact.at(cfg.analysis.lme, "lme", "analysis.lme")
        if extractor_kind(lme) != "vidtwin":
            raise UserError(f"analysis.lme={cfg.analysis.lme}: a Wan VAE extractor has no structure/motion latents; "
                            "expected a VidTwin lme artifact")
        return lme
    store = store_for(cfg)
    every = artifacts(store, "lme")
    vidtwin = [a for a in every if extractor_kind(a) == "vidtwin"]
    if not vidtwin:
        only_wan = " (only Wan VAE ones, which have no structure/motion latents)" if every else ""
        raise UserError(f"no VidTwin lme artifact under {store.root / 'lme'}{only_wan}; "
                        "run `cowvla train` first or pass analysis.lme=DIR")
    return vidtwin[-1]


def finished_runs(cfg: DictConfig, stage: str) -> pd.DataFrame:
    """Finished runs of ``stage`` in the local registry, oldest first."""
    runs = load_runs(runs_root(cfg))
    if runs.empty:
        return runs
    return runs[(runs["stage"] == stage) & (runs["status"] == "finished")]


def latest_run_artifact(cfg: DictConfig, runs: pd.DataFrame, stage: str, ablation: str) -> tuple[pd.Series, Artifact] | None:
    """The newest run of ``ablation`` in ``runs`` whose artifact still exists, with that artifact."""
    store = store_for(cfg)
    for _, run in runs[runs["ablation"] == ablation].iloc[::-1].iterrows():
        artifact = store.get(stage, run["key"])
        if artifact is not None:
            return run, artifact
    return None


def pretrain_of_eval(eval_artifact: Artifact) -> str | None:
    """Key of the pretrain artifact behind an eval artifact (via its finetune), None if it has none."""
    manifest = eval_artifact.manifest
    store = ArtifactStore(eval_artifact.path.parent.parent)
    finetune_key = manifest.get("inputs", {}).get("finetune") or manifest.get("config", {}).get("checkpoint_key")
    finetune = store.get("finetune", finetune_key) if finetune_key else None
    return None if finetune is None else finetune.manifest.get("inputs", {}).get("pretrain")


@dataclass
class LMEInputs:
    lme: Artifact
    data: Artifact


def find_lme(cfg: DictConfig, overrides: list[str]) -> Found:
    lme = vidtwin_lme(cfg)
    data = lme.input("data")
    return Found(LMEInputs(lme, data), {"lme": str(lme.path), "data": str(data.path)})


@dataclass
class SweepResults:
    name: str
    rows: list[str]
    long: pd.DataFrame  # row keys, suite, successes, n


def sweep_results(cfg: DictConfig, name: str, overrides: list[str]) -> Found:
    spec = load_sweep(name)
    if "optuna" in spec:
        raise UserError(f"sweep {name}: an Optuna study has no fixed grid to tabulate; expected a points or grid sweep")
    long = results_table(name, spec, overrides)
    if long.empty:
        raise UserError(f"sweep {name}: no finished run under {Path(cfg.paths.root) / cfg.paths.artifacts}; "
                        f"run `cowvla sweep {name} -m` first (with the same overrides)")
    return Found(SweepResults(name, list(spec.rows), long), {"sweep": name})


def ablation_figures() -> dict:
    """Ablation name → its ``figures`` config (which paper figures it takes part in, and how)."""
    from cowvla.config.compose import compose
    from cowvla.paths import ablation_names

    return {name: compose([f"ablation={name}"]).figures for name in ablation_names()}
