"""Dataclass schemas for the Hydra config tree in ``conf/``: the type of every key, not its value.

Registered in Hydra's ConfigStore as ``cowvla_schema``; ``conf/config.yaml`` lists it first in
its defaults, so every composed config is checked against these types and a misspelt key is
rejected. Values live in the YAML files only (``MISSING`` here), so there is one place to read
them. Model families (``model.*``) carry their own dataclasses in ``cowvla/models``; the
stage builders construct those and report unknown or ill-typed keys there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

SUITE_NAMES = ("spatial", "object", "goal", "long")


@dataclass
class OptimConf:
    """One trained stage's optimisation: AdamW, warm-up + cosine, clipping, checkpoints."""

    steps: int = MISSING
    batch_size: int = MISSING
    lr: float = MISSING
    weight_decay: float = MISSING
    warmup_steps: int = MISSING
    grad_clip: float = MISSING
    ckpt_every: int = MISSING
    log_every: int = MISSING


@dataclass
class BenchmarkConf:
    """The benchmark (``kind``: a key of `cowvla.benchmarks.BENCHMARKS`) and its data splits (stage ``data``).

    Keys a benchmark does not use stay null (their default here): the tabletop world generates its splits
    (``*_episodes_per_task`` ... ``clutter``); LIBERO imports them (``data.source``) and runs
    its simulator with ``views``, ``settle_steps`` and per-suite ``max_steps``.
    """

    kind: str = MISSING
    name: str = MISSING
    image_size: int = MISSING
    fps: int = MISSING
    suites: list[str] = MISSING
    demos_per_task: int = MISSING  # action-labelled demos per task (co-fine-tuning)
    task_indices: Optional[dict[str, Optional[list[int]]]] = MISSING  # suite -> tasks used; null / a suite null or absent: all ten
    seed: int = MISSING
    video_episodes_per_task: Optional[int] = None  # action-free robot video (LME and pre-training)
    play_episodes_per_task: Optional[int] = None  # extra tasks seen only in action-free video
    generic_videos: Optional[int] = None  # non-robot moving shapes (LME adaptation study)
    generic_frames: Optional[int] = None
    perturb_prob: Optional[float] = None  # DART-style perturbations in demos (recoveries)
    clutter: Optional[float] = None  # background clutter: 1 the full cluttered table, 0 a plain one
    views: Optional[list[str]] = None  # camera views of every keyframe, the main one first
    settle_steps: Optional[int] = None  # no-op steps after a reset before the policy acts
    max_steps: Optional[dict[str, int]] = None  # suite -> step limit of an episode


@dataclass
class DataConf:
    """Where an imported benchmark's training data lies (``cowvla data import`` writes it)."""

    source: Optional[str] = MISSING  # a LeRobot v3.0 dataset directory; null for a generated benchmark


@dataclass
class VQStageConf:
    optim: OptimConf = field(default_factory=OptimConf)
    holdout_frames: int = MISSING
    max_train_frames: int = MISSING


@dataclass
class FastStageConf:
    vocab_size: int = MISSING
    scale: float = MISSING
    holdout_fraction: float = MISSING


@dataclass
class TextStageConf:
    vocab_size: int = MISSING


@dataclass
class TokenizerConf:
    vq: VQStageConf = field(default_factory=VQStageConf)
    fast: FastStageConf = field(default_factory=FastStageConf)
    text: TextStageConf = field(default_factory=TextStageConf)


@dataclass
class LMEConf:
    """Latent motion extractor training (stage ``lme``)."""

    kind: str = MISSING  # a key of cowvla.stages.lme.EXTRACTORS
    clip_len: int = MISSING  # f, frames per clip
    clip_stride: int = MISSING
    generic_steps: int = MISSING  # >0: train on the generic split first, then adapt on robot video
    disc_lr: float = MISSING
    optim: OptimConf = field(default_factory=OptimConf)
    holdout_clips: int = MISSING
    probe_clips: int = 0  # VidTwin: demo clips of the z_m / z_s displacement probes (0: no probes)


@dataclass
class LAMConf:
    """Latent-action model training (stage ``lam``; LAPA / villa-X style baselines)."""

    kind: str = MISSING  # "none" or a key of cowvla.stages.lam.MODELS
    optim: OptimConf = field(default_factory=OptimConf)
    frame_gap: int = MISSING  # steps between the clip's frames (LAPA: a pair ~0.6 s apart)
    clip_frames: int = MISSING  # villa-X transitions per clip


@dataclass
class PretrainConf:
    """VLA pre-training (stage ``pretrain``), paper §3.3: ``[T, v1, Q, vf]``."""

    enabled: bool = MISSING
    layout: str = MISSING  # a key of cowvla.stages.pretrain.LAYOUTS
    target: str = MISSING  # what the query regresses: a key of cowvla.stages.latents.TARGETS, or "none"
    use_v1: bool = MISSING  # CE on v1 tokens
    use_vf: bool = MISSING  # CE on vf tokens ("motion & cot"); False is the "motion" variant
    latent_weight: float = MISSING
    clip_len: int = MISSING  # f
    window_stride: int = MISSING  # steps between the starts of consecutive pre-training clips
    n_frames: int = MISSING  # multiframe layout: frames per sequence (UniVLA 6, CoT-VLA 2)
    frame_gap: int = MISSING  # multiframe layout: steps between frames (~1 s at 10 fps)
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class FinetuneConf:
    """Co-fine-tuning (stage ``finetune``), paper §3.4."""

    n_keyframes: int = MISSING  # N
    chunk_len: int = MISSING  # l_a
    window_stride: int = MISSING  # steps between the starts of consecutive training windows
    demos_per_task: Optional[int] = MISSING  # co-fine-tune on the first k demos of each task; null: all
    lambda1: float = MISSING  # latent-motion loss weight
    lambda2: float = MISSING  # keyframe visual-token loss weight
    chunk_regression_weight: float = MISSING  # auxiliary L1 of each chunk regressed at its boa; 0: off (paper)
    image_shift: int = MISSING  # random translation (pixels) of the stem's observed images in training; 0: off
    use_query: bool = MISSING
    init_from_pretrain: bool = MISSING
    curve_every: int = MISSING  # closed-loop learning-curve point every this many steps; 0: off
    curve_episodes_per_task: int = MISSING  # evaluation states per task at each curve point
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class EvalConf:
    policy: str = MISSING  # a key of cowvla.stages.eval.POLICIES
    checkpoint: Optional[str] = MISSING
    episodes_per_task: int = MISSING
    batch_size: int = MISSING
    n_videos: int = MISSING
    suites: list[str] = MISSING
    temperature: float = MISSING
    initial_states: str = MISSING  # eval (fixed held-out seeds) | validation (for choices) | demos (seen in training)


@dataclass
class StateBCConf:
    encoder: str = MISSING  # mlp | entities
    hidden: int = MISSING
    depth: int = MISSING
    text_dim: int = MISSING
    entity_dim: int = MISSING
    entity_layers: int = MISSING
    entity_heads: int = MISSING
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class PixelBCConf:
    width: int = MISSING
    keypoints: int = MISSING
    groups: int = MISSING
    shift: int = MISSING
    hidden: int = MISSING
    text_dim: int = MISSING
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class ReferenceConf:
    """The ladder's reference policies (stages ``state_bc`` and ``pixel_bc``)."""

    rows: list[str] = MISSING  # reference policies `cowvla train` prints
    state_bc: StateBCConf = field(default_factory=StateBCConf)
    pixel_bc: PixelBCConf = field(default_factory=PixelBCConf)


@dataclass
class TrackerConf:
    kind: str = MISSING  # wandb | none
    mode: str = MISSING  # offline | online | disabled
    project: str = MISSING
    entity: Optional[str] = MISSING


@dataclass
class PathsConf:
    root: str = MISSING
    artifacts: str = MISSING
    runs: str = MISSING


@dataclass
class StagesConf:
    force: list[str] = MISSING


@dataclass
class PerfConf:
    """Switches that change how fast a stage trains, not what it computes (not hashed)."""

    prefetch: bool = MISSING  # collate the next batch on a background thread
    attention: str = MISSING  # sdpa | eager
    compile: bool = MISSING  # torch.compile each decoder layer
    shard: str = MISSING  # none | fsdp2 (cowvla.training.sharding)
    cpu_bf16: bool = MISSING  # bf16 autocast when training on CPU (CUDA always trains with it)


@dataclass
class ArtifactsConf:
    verify: str = MISSING  # size | full: what reusing an artifact checks (cowvla.artifacts.VERIFY_LEVELS)
    on_damage: str = MISSING  # error | rebuild (cowvla.artifacts.DAMAGE_POLICIES)


@dataclass
class AnalysisConf:
    """``cowvla analyze WHAT``: which artifacts and runs to read, and how much to compute."""

    out: Optional[str] = MISSING  # output folder; None: <paths.root>/analysis/<WHAT>
    lme: Optional[str] = MISSING  # an lme artifact folder; None: the latest VidTwin lme artifact
    n_clips: int = MISSING  # motion-clusters: clips of the video split, spread evenly over episodes
    k: int = MISSING  # motion-clusters: KMeans clusters
    length: int = MISSING  # motion-clusters: steps each clip's trajectory is resampled to
    n_demos: int = MISSING  # cross-recon / sm-recon: demos of the lme's data, spread evenly
    n_examples: int = MISSING  # future-frames: demo episodes, one figure row each
    ablations: Optional[list[str]] = MISSING  # future-frames / efficiency; None: each one's default list
    sweep: Optional[str] = MISSING  # sensitivity (None: n_la_grid) and tables (required)
    seed: int = MISSING  # shuffled-mask baseline, KMeans, example choice
    checkpoint: Optional[str] = MISSING  # policy-probes: a finetune artifact folder; None: the latest one
    probe_episodes: int = MISSING  # policy-probes: expert episodes per task of every evaluation suite
    bench: Optional[str] = MISSING  # efficiency: a bench_train.json; None: the latest bench run's (else training runs)


@dataclass
class FiguresConf:
    """Where a variant appears in the paper's figures; an ablation file declares it."""

    family: Optional[str] = None  # its group in Fig. 6 (efficiency); None: not in that chart
    future_frames: bool = False  # a row of Fig. 5 (future frames) by default


@dataclass
class CowvlaConf:
    experiment: str = MISSING
    ablation: Optional[str] = None  # set by the ablation file, if any
    preset: str = MISSING
    seed: int = MISSING
    device: str = MISSING  # auto | cpu | cuda
    threads: int = MISSING  # torch threads per process; 0: torch's default (all cores)
    benchmark: BenchmarkConf = field(default_factory=BenchmarkConf)
    data: DataConf = field(default_factory=DataConf)
    tokenizer: TokenizerConf = field(default_factory=TokenizerConf)
    lme: LMEConf = field(default_factory=LMEConf)
    lam: LAMConf = field(default_factory=LAMConf)
    pretrain: PretrainConf = field(default_factory=PretrainConf)
    finetune: FinetuneConf = field(default_factory=FinetuneConf)
    eval: EvalConf = field(default_factory=EvalConf)
    reference: ReferenceConf = field(default_factory=ReferenceConf)
    tracker: TrackerConf = field(default_factory=TrackerConf)
    paths: PathsConf = field(default_factory=PathsConf)
    stages: StagesConf = field(default_factory=StagesConf)
    perf: PerfConf = field(default_factory=PerfConf)
    artifacts: ArtifactsConf = field(default_factory=ArtifactsConf)
    analysis: AnalysisConf = field(default_factory=AnalysisConf)
    figures: FiguresConf = field(default_factory=FiguresConf)
    # Model family configs (sizes), set by the preset; validated by each family's dataclass.
    model: Any = field(default_factory=dict)
    sweep: Any = field(default_factory=dict)


def register_schema() -> None:
    ConfigStore.instance().store(name="cowvla_schema", node=CowvlaConf)
