"""The analyses behind ``cowvla analyze WHAT``: each is a ``find_*`` that locates its inputs
(raising `UserError` when nothing matches, before anything is written) and a ``run_*`` that
computes from them and writes PNG + CSV (+ JSON) files through the figure modules.

    cowvla analyze motion-clusters analysis.k=4        # appendix: latent-motion clusters
    cowvla analyze cross-recon                        # Fig. 4 + arm-mask numbers
    cowvla analyze sm-recon                           # Fig. 3
    cowvla analyze future-frames                      # Fig. 5
    cowvla analyze efficiency                         # Fig. 6
    cowvla analyze sensitivity                        # appendix: N x l_a
    cowvla analyze tables analysis.sweep=lambda_grid  # Tables 3-6
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from omegaconf import DictConfig

from analysis.clips import (ENCODE_BATCH, clip_steps, demo_windows, encode, evenly, from_clips, motion_features,
                            replay_arm_masks, spread_windows, to_clips)
from analysis.cross_recon import (analyze_cross_recon, mask_fraction, plot_cross_recon, shuffled_mask_baseline,
                                  sign_test, trajectory_error)
from analysis.efficiency import plot_efficiency
from analysis.future_frames import plot_future_frames
from analysis.motion_clusters import cluster_motion, plot_cluster_examples, plot_motion_clusters
from analysis.policy_probes import collect_states, fit_probes, plot_probes
from analysis.sensitivity import plot_sensitivity
from analysis.sm_recon import plot_sm_recon
from analysis.sources import (artifacts, finished_runs, latest_run_artifact, pretrain_of_eval,
                              vidtwin_lme)
from analysis.tables import success_table, write_table
from cowvla.artifacts import Artifact, write_json_atomic
from cowvla.stages.sweeps import load_sweep, results_table
from cowvla.data.lerobot import LeRobotDataset
from cowvla.envs.tabletop import all_tasks
from cowvla.errors import UserError
from cowvla.models.vla.generation import generate_visual_tokens
from cowvla.models.vla.sequences import build_multiframe_pretrain, build_pretrain
from cowvla.paths import sweep_names
from cowvla.data.frames import to_uint8
from cowvla.stages.lme import load_extractor
from cowvla.stages.pipeline import runs_root, store_for
from cowvla.stages.finetune import load_policy
from cowvla.stages.vla_common import load_decoder, text_ids
from cowvla.tokenizers.text import TextIds
from cowvla.stages.vq import load_tokenizer, load_tokens
from cowvla.training.loop import pick_device

FUTURE_ABLATIONS = ("univla_style", "cot_vla_style", "motion_cot")
# Fig. 6 groups. structure_latent / motion_latent pre-train the query on a compact latent of the
# clip without our co-fine-tuning terms, so they sit with the latent-action baselines; wan_latent
# is our recipe with another extractor. wo_la has no pre-training, hence no throughput to plot.
FAMILIES = {
    "univla_style": "world model", "cot_vla_style": "world model",
    "lapa_style": "latent action", "villa_x_style": "latent action",
    "structure_latent": "latent action", "motion_latent": "latent action",
    "motion": "ours", "motion_cot": "ours", "wan_latent": "ours",
}
SENSITIVITY_ROWS = {"finetune.n_keyframes": "N", "finetune.chunk_len": "l_a"}


@dataclass
class Found:
    """What ``find_*`` located: the value ``run_*`` takes, where it came from, what was skipped."""

    value: Any
    sources: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class Written:
    """What ``run_*`` wrote, and the headline numbers (the run's summary)."""

    files: list[Path]
    metrics: dict[str, float] = field(default_factory=dict)

    @property
    def pngs(self) -> list[Path]:
        return [f for f in self.files if f.suffix == ".png"]


def _at_least(key: str, value: int, low: int) -> None:
    if value < low:
        raise UserError(f"{key}={value}: must be >= {low}")


def _write_json(path: Path, data: dict) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, data)
    return path


# --- the extractor's figures: motion-clusters, cross-recon, sm-recon ------------------------------

@dataclass
class LMEInputs:
    lme: Artifact
    data: Artifact


def find_lme(cfg: DictConfig, overrides: list[str]) -> Found:
    lme = vidtwin_lme(cfg)
    data = lme.input("data")
    return Found(LMEInputs(lme, data), {"lme": str(lme.path), "data": str(data.path)})


def run_motion_clusters(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Encode ~``analysis.n_clips`` clips of the video split and cluster their motion trajectories."""
    a = cfg.analysis
    _at_least("analysis.k", a.k, 1)
    _at_least("analysis.length", a.length, 2)
    _at_least("analysis.n_clips", a.n_clips, max(2, a.k))
    device = pick_device(cfg.device)
    extractor = load_extractor(inputs.lme.path, device)
    steps = clip_steps(extractor, inputs.lme)
    video = LeRobotDataset(inputs.data.path / "video")
    windows = spread_windows(video.episode_lengths, int(steps[-1]) + 1, a.n_clips)
    if len(windows) < max(2, a.k):
        raise UserError(f"{inputs.data.path / 'video'}: only {len(windows)} clips of {steps[-1] + 1} frames; "
                        f"need at least {max(2, a.k)} for analysis.k={a.k}")
    clips = np.stack([video.frames(e, t + steps) for e, t in windows])  # (M, f, H, W, 3)
    features = np.concatenate([motion_features(enc) for enc in encode(extractor, clips, device)])  # (M, f, D)
    tasks = all_tasks()
    labels = [tasks[i].name for i in video.task_indices[windows[:, 0]]]
    result = cluster_motion(list(features), length=a.length, k=a.k, seed=a.seed, task_labels=labels)
    panel_a = plot_motion_clusters(result, out)
    panel_b = plot_cluster_examples(result, list(clips), out, seed=a.seed)
    metrics = {"purity": result.purity, "explained_variance_pc1": float(result.explained_variance[0]),
               "explained_variance_pc2": float(result.explained_variance[1]), "n_clips": len(clips), "k": a.k}
    summary = _write_json(out / "motion_clusters.json", {
        **metrics, "tasks": len(set(labels)), "cluster_sizes": np.bincount(result.labels, minlength=a.k).tolist(),
        "feature_dim": int(features.shape[-1]), "lme": str(inputs.lme.path),
    })
    return Written([panel_a.png, panel_a.csv, panel_b.png, panel_b.csv, summary], metrics)


@torch.no_grad()
def _demo_clips(cfg: DictConfig, inputs: LMEInputs):
    """The demos' most-moving clips, their static versions, and every decode the figures need."""
    _at_least("analysis.n_demos", cfg.analysis.n_demos, 1)
    device = pick_device(cfg.device)
    extractor = load_extractor(inputs.lme.path, device)
    steps = clip_steps(extractor, inputs.lme)
    demos = LeRobotDataset(inputs.data.path / "demos")
    windows = demo_windows(demos, steps, cfg.analysis.n_demos)
    if not windows:
        raise UserError(f"{inputs.data.path / 'demos'}: no demo has the {steps[-1] + 1} frames of a clip")
    motion = np.stack([demos.frames(e, t + steps) for e, t, _ in windows])  # (B, f, H, W, 3)
    structure = np.repeat(motion[:, :1], len(steps), axis=1)  # first frame held for f frames
    chunks = [_decodes(extractor, structure[i : i + ENCODE_BATCH], motion[i : i + ENCODE_BATCH], device)
              for i in range(0, len(motion), ENCODE_BATCH)]
    decodes = {name: np.concatenate([c[name] for c in chunks]) for name in chunks[0]}
    return demos, windows, steps, motion, structure, decodes


def _decodes(extractor, structure: np.ndarray, motion: np.ndarray, device) -> dict[str, np.ndarray]:
    """Every decode of (structure clip, motion clip) pairs the figures use, as uint8 clips."""
    enc_s = extractor.encode(to_clips(structure, device))
    enc_m = extractor.encode(to_clips(motion, device))
    decodes = {
        "cross": extractor.decode(enc_s.z_s, enc_m.z_m_h, enc_m.z_m_w),
        "structure_recon": extractor.decode(enc_s.z_s, enc_s.z_m_h, enc_s.z_m_w),
        "structure_only": extractor.decode_structure_only(enc_s.z_s),
        "recon": extractor.decode(enc_m.z_s, enc_m.z_m_h, enc_m.z_m_w),
        "motion_only": extractor.decode_motion_only(enc_m.z_m_h, enc_m.z_m_w),
        "s_recon": extractor.decode_structure_only(enc_m.z_s),
    }
    return {name: from_clips(clips) for name, clips in decodes.items()}


def run_cross_recon(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Fig. 4 on demos: structure = a demo's first clip frame held still, motion = the clip itself.

    The change is measured as |Cross-Recon − the extractor's reconstruction of the structure
    clip|: both decode the same z_s and differ only in z_m, so the decoder's own error (blur,
    colour shift), which |Cross-Recon − Structure input| would spread over every pixel, cancels.
    The figure uses the same baseline (its Structure row is that reconstruction) so its heatmap,
    trajectory and numbers agree. The fractions against the raw input and against the
    structure-only decode are kept in the CSV for comparison.

    ``mask_fraction`` compares frame by frame: the change in frame t against frame t's arm region
    (the arm at t and at the clip's start), with a shuffled baseline that moves the whole region
    sequence by one random shift. ``clip_mask_fraction`` is the coarser time-averaged version
    (mean change map against every pixel the arm covers in the clip), whose large mask makes
    chance high.
    """
    rng = np.random.default_rng(cfg.analysis.seed)
    demos, windows, steps, motion, structure, dec = _demo_clips(cfg, inputs)
    masks = replay_arm_masks(demos, [e for e, _, _ in windows], inputs.data.manifest["config"]["benchmark"])
    height, width = motion.shape[2:4]
    rows = []
    for b, ((e, t0, path), mask) in enumerate(zip(windows, masks)):
        result = analyze_cross_recon(dec["structure_recon"][b], dec["cross"][b])
        # Frame t of the cross-recon differs from the still structure clip where the arm is at t
        # (it appears) and where it was at the clip's start (it leaves): that is frame t's arm region.
        region = mask[t0 + steps] | mask[t0][None]
        arm = mask[t0 + steps].any(axis=0)  # every pixel the arm covers during the clip
        truth = demos.state(e)[t0 + steps]
        shuffled = np.atleast_1d(_safe(shuffled_mask_baseline, result.diff, region, rng))  # [NaN]: no change
        shuffled_clip = np.atleast_1d(_safe(shuffled_mask_baseline, result.mean_map, arm, rng))
        row = dict(episode=e, start=t0, ee_path_px=path, mask_area=float(region.mean()),
                   mask_fraction=_safe(mask_fraction, result.diff, region),
                   shuffled_mean=float(shuffled.mean()), shuffled_p95=float(np.percentile(shuffled, 95)),
                   clip_mask_area=float(arm.mean()), clip_mask_fraction=_safe(mask_fraction, result.mean_map, arm),
                   clip_shuffled_mean=float(shuffled_clip.mean()))
        for name, base in (("vs_input", structure[b]), ("vs_structure_only", dec["structure_only"][b])):
            row[f"mask_fraction_{name}"] = _safe(mask_fraction, analyze_cross_recon(base, dec["cross"][b]).diff, region)
        try:
            error = trajectory_error(result.trajectory, truth)
            row.update(traj_err_mean=error.mean, traj_err_max=error.max)
        except ValueError:  # no frame changed at all: nothing to track
            row.update(traj_err_mean=np.nan, traj_err_max=np.nan)
        row.update(static_guess_err=float(np.linalg.norm(truth - truth[0], axis=1).mean()),
                   centre_guess_err=float(np.linalg.norm(truth - [(width - 1) / 2, (height - 1) / 2], axis=1).mean()))
        rows.append(row)
    table = pd.DataFrame(rows)
    shown = int(np.argmax(table["ee_path_px"]))
    figure = plot_cross_recon(dec["structure_recon"][shown], motion[shown], dec["cross"][shown], out)
    per_demo = out / "cross_recon_demos.csv"
    table.to_csv(per_demo, index=False)
    metrics = {k: float(table[k].mean()) for k in table.columns if k not in ("episode", "start")}
    metrics["n_demos"] = len(table)
    try:
        test = sign_test(table["mask_fraction"], table["shuffled_mean"])
        metrics.update(beats_shuffled=test.wins / test.n, sign_test_p=test.p_value)
    except ValueError:  # no demo changed at all: nothing to test
        metrics.update(beats_shuffled=np.nan, sign_test_p=np.nan)
    summary = _write_json(out / "cross_recon.json", {"mean": metrics, "shown_episode": int(table["episode"][shown]),
                                                     "baseline": "structure_recon", "lme": str(inputs.lme.path)})
    return Written([figure.png, figure.csv, per_demo, summary], metrics)


def _safe(fn, *args):
    """``fn(*args)``, or NaN where the numbers are undefined (no change at all, no estimate)."""
    try:
        return fn(*args)
    except ValueError:
        return np.nan


def run_sm_recon(cfg: DictConfig, inputs: LMEInputs, out: Path) -> Written:
    """Fig. 3 for the demo clip whose arm moves most: its first and last frames."""
    _, windows, _, motion, _, dec = _demo_clips(cfg, inputs)
    b = int(np.argmax([path for *_, path in windows]))
    figure = plot_sm_recon(motion[b], dec["recon"][b], dec["motion_only"][b], dec["s_recon"][b], out, frames=(0, -1))
    data = pd.read_csv(figure.csv)
    metrics = {f"psnr_db/{panel}": float(v) for panel, v in data.groupby("panel")["psnr_db"].mean().items()
               if panel != "Orig."}
    metrics["episode"] = windows[b][0]
    return Written([figure.png, figure.csv], metrics)


# --- future frames (Fig. 5) ----------------------------------------------------------------------

@dataclass
class Chain:
    """One pre-trained decoder and what it was trained from; it predicts ``horizon`` steps on."""

    ablation: str
    pretrain: Artifact
    vq: Artifact
    data: Artifact
    horizon: int
    query: bool  # the prompt carries Q ([T, v1, Q, boi]) rather than [T, v1, boi]


def find_future_frames(cfg: DictConfig, overrides: list[str]) -> Found:
    ablations = list(cfg.analysis.ablations or FUTURE_ABLATIONS)
    runs = finished_runs(cfg, "pretrain")
    chains, notes = [], []
    for name in ablations:
        found = latest_run_artifact(cfg, runs, "pretrain", name)
        if found is None:
            notes.append(f"{name}: no finished pretrain run (with its artifact); skipped")
            continue
        pre = found[1].manifest["config"]["pretrain"]
        if pre["layout"] == "latent" and pre["use_vf"]:
            horizon, query = pre["clip_len"] - 1, pre["target"] != "none"
        elif pre["layout"] == "multiframe":
            horizon, query = pre["frame_gap"], False
        else:
            notes.append(f"{name}: pre-trained without a future frame (layout {pre['layout']}, "
                         f"use_vf {pre['use_vf']}); skipped")
            continue
        chains.append(Chain(name, found[1], found[1].input("vq"), found[1].input("data"), horizon, query))
    if not chains:
        raise UserError(f"no pretrain run of {', '.join(ablations)} that predicts frames under {runs_root(cfg)}; "
                        "run `cowvla train +ablation=motion_cot` first")
    same = [c for c in chains if c.data.key == chains[0].data.key]
    notes += [f"{c.ablation}: trained on another dataset ({c.data.path}); skipped" for c in chains if c not in same]
    return Found(same, {c.ablation: str(c.pretrain.path) for c in same}, notes)


def future_prompt(text_ids: list[int], v1: np.ndarray, layout, query: bool) -> list[int]:
    """The pre-training sequence up to its future frame: ``bos T boi v1 eoi [Q] boi``."""
    if query:
        seq = build_pretrain(text_ids, v1, None, layout, use_query=True)  # bos T boi v1 eoi Q eos
    else:
        seq = build_multiframe_pretrain(text_ids, [v1], layout)  # bos T boi v1 eoi eos
    ids = seq.input_ids.tolist()
    assert ids[-1] == layout.eos_id
    return ids[:-1] + [layout.boi_id]


@torch.no_grad()
def _predict(chain: Chain, demos: LeRobotDataset, episodes: np.ndarray, text: TextIds, device) -> np.ndarray:
    model, _ = load_decoder(chain.pretrain.path, device)
    vq = load_tokenizer(chain.vq.path, device)
    tokens = load_tokens(chain.vq.path, "demos")
    first = np.concatenate([[0], np.cumsum(demos.episode_lengths)])[episodes]  # flat index of each frame 0
    prompts = [future_prompt(text(demos.instructions[e]), tokens[i], model.layout, chain.query)
               for e, i in zip(episodes, first)]
    generated = generate_visual_tokens(model, prompts, vq.tokens_per_image)
    return to_uint8(vq.decode_ids(torch.as_tensor(generated.local_ids, device=device)))


def _short(label: str, n: int = 28) -> str:
    """A figure row label that fits beside a row of images."""
    return label if len(label) <= n else label[: n - 1] + "…"


def run_future_frames(cfg: DictConfig, chains: list[Chain], out: Path) -> Written:
    """Per demo (frame 0 as v1), each chain's predicted future frame beside the true one.

    Chains whose future lies a different number of steps ahead (UniVLA's frames are frame_gap
    apart, CoT-VLA's and ours f − 1) are compared with their own truth, one figure per horizon.
    """
    _at_least("analysis.n_examples", cfg.analysis.n_examples, 1)
    device = pick_device(cfg.device)
    data = chains[0].data
    demos = LeRobotDataset(data.path / "demos")
    episodes = evenly(demos.num_episodes, cfg.analysis.n_examples)
    text = text_ids(data.path)
    tasks = all_tasks()
    names = [_short(f"{tasks[i].suite}/{tasks[i].name}") for i in demos.task_indices[episodes]]
    initial = np.stack([demos.frames(e, [0])[0] for e in episodes])
    files, metrics = [], {}
    horizons = sorted({c.horizon for c in chains})
    for h in horizons:
        group = [c for c in chains if c.horizon == h]
        truth = np.stack([demos.frames(e, [min(h, demos.episode_lengths[e] - 1)])[0] for e in episodes])
        predictions = {c.ablation: _predict(c, demos, episodes, text, device) for c in group}
        stem = "future_frames" if len(horizons) == 1 else f"future_frames_h{h}"
        figure = plot_future_frames(predictions, truth, out, initial=initial, tasks=names, stem=stem)
        files += [figure.png, figure.csv]
        for method, part in pd.read_csv(figure.csv).groupby("method"):
            metrics[f"psnr_db/{method}"] = float(part["psnr_db"].mean())
            metrics[f"change_ratio/{method}"] = float(part["change_ratio"].mean())
            metrics[f"horizon/{method}"] = h
    return Written(files, metrics)


# --- efficiency (Fig. 6) -------------------------------------------------------------------------

def find_efficiency(cfg: DictConfig, overrides: list[str]) -> Found:
    """Per ablation, the latest pretrain run and the latest checkpoint eval run of a chain built on it."""
    ablations = list(cfg.analysis.ablations or FAMILIES)
    unknown = [a for a in ablations if a not in FAMILIES]
    if unknown:
        raise UserError(f"analysis.ablations: {unknown[0]!r} has no place in Fig. 6 (wo_la has no pre-training to "
                        f"time); expected some of {', '.join(FAMILIES)}")
    pretrains, evals = finished_runs(cfg, "pretrain"), finished_runs(cfg, "eval")
    store, rows, notes = store_for(cfg), [], []
    for name in ablations:
        found = latest_run_artifact(cfg, pretrains, "pretrain", name)
        if found is None:
            notes.append(f"{name}: no finished pretrain run; skipped")
            continue
        pre_run, pretrain = found
        ev_run = None
        for _, run in evals[evals["ablation"] == name].iloc[::-1].iterrows():
            artifact = store.get("eval", run["key"])
            if (artifact is not None and artifact.manifest["config"]["eval"]["policy"] == "checkpoint"
                    and pretrain_of_eval(artifact) == pretrain.key):
                ev_run = run
                break
        if ev_run is None:
            notes.append(f"{name}: no finished checkpoint eval run of a chain on pretrain {pretrain.key}; skipped")
            continue
        rows.append(dict(variant=name, family=FAMILIES[name], tokens_per_s=pre_run.get("summary.tokens_per_s"),
                         samples_per_s=pre_run.get("summary.samples_per_s"), success=ev_run.get("summary.success/average"),
                         peak_mem_gb=pre_run.get("summary.peak_memory_gb"), pretrain_run=pre_run["run_id"],
                         eval_run=ev_run["run_id"]))
    if not rows:
        raise UserError(f"no ablation has both a finished pretrain run and a checkpoint eval run under {runs_root(cfg)}; "
                        "run `cowvla train +ablation=NAME` first")
    return Found(pd.DataFrame(rows), {"runs": str(runs_root(cfg))}, notes)


def run_efficiency(cfg: DictConfig, runs: pd.DataFrame, out: Path) -> Written:
    figure = plot_efficiency(runs, out)
    sources = out / "efficiency_runs.csv"
    runs.to_csv(sources, index=False)
    metrics = {f"{k}/{r.variant}": float(getattr(r, k)) for r in runs.itertuples() for k in ("tokens_per_s", "success")}
    return Written([figure.png, figure.csv, sources], metrics)


# --- sweeps: sensitivity, tables -----------------------------------------------------------------

@dataclass
class SweepResults:
    name: str
    rows: list[str]
    long: pd.DataFrame  # row keys, suite, successes, n


def _sweep_results(cfg: DictConfig, name: str, overrides: list[str]) -> Found:
    spec = load_sweep(name)
    if "optuna" in spec:
        raise UserError(f"sweep {name}: an Optuna study has no fixed grid to tabulate; expected a points or grid sweep")
    long = results_table(name, spec, overrides)
    if long.empty:
        raise UserError(f"sweep {name}: no finished run under {Path(cfg.paths.root) / cfg.paths.artifacts}; "
                        f"run `cowvla sweep {name} -m` first (with the same overrides)")
    return Found(SweepResults(name, list(spec.rows), long), {"sweep": name})


def find_sensitivity(cfg: DictConfig, overrides: list[str]) -> Found:
    found = _sweep_results(cfg, cfg.analysis.sweep or "n_la_grid", overrides)
    missing = [k for k in SENSITIVITY_ROWS if k not in found.value.rows]
    if missing:
        raise UserError(f"sweep {found.value.name}: its rows {found.value.rows} lack {missing}; "
                        "sensitivity needs a sweep over finetune.n_keyframes and finetune.chunk_len")
    return found


def run_sensitivity(cfg: DictConfig, results: SweepResults, out: Path) -> Written:
    long = results.long.rename(columns=SENSITIVITY_ROWS)
    figure = plot_sensitivity(long.assign(success=long["successes"] / long["n"]), out)
    data = pd.read_csv(figure.csv)
    average = data[data["suite"] == "Average"]
    return Written([figure.png, figure.csv], {"best_average_success": float(average["success"].max())})


def find_tables(cfg: DictConfig, overrides: list[str]) -> Found:
    if cfg.analysis.sweep is None:
        raise UserError(f"tables: name a sweep with analysis.sweep=NAME, one of {', '.join(sweep_names())}")
    return _sweep_results(cfg, cfg.analysis.sweep, overrides)


def run_tables(cfg: DictConfig, results: SweepResults, out: Path) -> Written:
    table = success_table(results.long, row_keys=results.rows)
    files = write_table(table, out, results.name)
    metrics = {"rows": len(table.keys), "best_average": float(table.rate["Average"].max())}
    return Written([files.csv, files.md, files.tex], metrics)


def find_policy_probes(cfg: DictConfig, overrides: list[str]) -> Found:
    if cfg.analysis.checkpoint is not None:
        finetune = Artifact.at(cfg.analysis.checkpoint, "finetune", "analysis.checkpoint")
    else:
        every = artifacts(store_for(cfg), "finetune")
        if not every:
            raise UserError(f"no finetune artifact under {store_for(cfg).root}; run `cowvla train +ablation=motion_cot` "
                            "first or pass analysis.checkpoint=DIR")
        finetune = every[-1]
    return Found(finetune, {"finetune": str(finetune.path)})


def run_policy_probes(cfg: DictConfig, finetune: Artifact, out: Path) -> Written:
    """Ridge probes from the policy's decision-point state (and from the frame's VQ codes) to the
    end effector, the object to pick, the place region and the expert's action."""
    _at_least("analysis.probe_episodes", cfg.analysis.probe_episodes, 1)
    policy = load_policy(finetune, pick_device(cfg.device))
    # The frames must be the size the policy's tokenizer was trained on, whatever the preset now.
    states = collect_states(policy, list(cfg.eval.suites), cfg.analysis.probe_episodes, policy.visual.config.image_size,
                            seed=cfg.analysis.seed, clutter=cfg.benchmark.clutter)
    table = fit_probes(states)
    figure = plot_probes(table, out)
    metrics = {f"r2/{r.features}/{r.target}".replace(" ", "_"): r.r2 for r in table.itertuples()}
    summary = _write_json(out / "policy_probes.json", {"r2": metrics, "n_states": len(states.targets),
                                                       "finetune": str(finetune.path)})
    return Written([figure.png, figure.csv, summary], metrics)
