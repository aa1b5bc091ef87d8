"""Dataclass schemas for the Hydra config tree in ``conf/``.

Registered in Hydra's ConfigStore as ``cowvla_schema``; ``conf/config.yaml`` lists it first in
its defaults, so every composed config is checked against these types and a misspelt key is
rejected. Model families (``model.*``) carry their own dataclasses in ``cowvla/models``; the
stage builders construct those and report unknown or ill-typed keys there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore

SUITE_NAMES = ("spatial", "object", "goal", "long")


@dataclass
class OptimConf:
    """One trained stage's optimisation: AdamW, warm-up + cosine, clipping, checkpoints."""

    steps: int = 500
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 0.01
    warmup_steps: int = 50
    grad_clip: float = 1.0
    ckpt_every: int = 100
    log_every: int = 10


@dataclass
class BenchmarkConf:
    """The built-in tabletop world and its data splits (stage ``data``)."""

    name: str = "tabletop"
    image_size: int = 64
    fps: int = 10
    suites: list[str] = field(default_factory=lambda: list(SUITE_NAMES))
    video_episodes_per_task: int = 20  # action-free robot video (LME and pre-training)
    play_episodes_per_task: int = 10  # extra tasks seen only in action-free video
    demos_per_task: int = 10  # action-labelled demos (co-fine-tuning)
    generic_videos: int = 64  # non-robot moving shapes (LME adaptation study)
    generic_frames: int = 32
    perturb_prob: float = 0.3  # DART-style perturbations in demos (recoveries)
    task_indices: Optional[dict[str, list[int]]] = None  # suite -> tasks used; None / a suite absent: all ten
    clutter: float = 1.0  # background clutter: 1 the full cluttered table, 0 a plain one
    seed: int = 0


@dataclass
class VQStageConf:
    optim: OptimConf = field(default_factory=lambda: OptimConf(steps=600, lr=1e-3, weight_decay=0.0))
    holdout_frames: int = 256
    max_train_frames: int = 20000


@dataclass
class FastStageConf:
    vocab_size: int = 1024
    scale: float = 10.0
    holdout_fraction: float = 0.1


@dataclass
class TextStageConf:
    vocab_size: int = 256


@dataclass
class TokenizerConf:
    vq: VQStageConf = field(default_factory=VQStageConf)
    fast: FastStageConf = field(default_factory=FastStageConf)
    text: TextStageConf = field(default_factory=TextStageConf)


@dataclass
class LMEConf:
    """Latent motion extractor training (stage ``lme``)."""

    kind: str = "vidtwin"  # a key of cowvla.stages.lme.EXTRACTORS
    clip_len: int = 16  # f, frames per clip
    clip_stride: int = 1
    generic_steps: int = 0  # >0: train on the generic split first, then adapt on robot video
    disc_lr: float = 2e-4
    optim: OptimConf = field(default_factory=lambda: OptimConf(steps=400, batch_size=8, lr=5e-4, weight_decay=0.0))
    holdout_clips: int = 16


@dataclass
class LAMConf:
    """Latent-action model training (stage ``lam``; LAPA / villa-X style baselines)."""

    kind: str = "none"  # "none" or a key of cowvla.stages.lam.MODELS
    optim: OptimConf = field(default_factory=lambda: OptimConf(steps=300, lr=1e-3, weight_decay=0.0))
    frame_gap: int = 6  # LAPA pairs ~0.6 s apart at 10 fps
    clip_frames: int = 4  # villa-X transitions per clip


@dataclass
class PretrainConf:
    """VLA pre-training (stage ``pretrain``), paper §3.3: ``[T, v1, Q, vf]``."""

    enabled: bool = True
    layout: str = "latent"  # a key of cowvla.stages.pretrain.LAYOUTS
    target: str = "motion"  # what the query regresses: a key of cowvla.stages.latents.TARGETS, or "none"
    use_v1: bool = True  # CE on v1 tokens
    use_vf: bool = True  # CE on vf tokens ("motion & cot"); False is the "motion" variant
    latent_weight: float = 1.0
    clip_len: int = 16  # f
    window_stride: int = 2  # steps between the starts of consecutive pre-training clips
    n_frames: int = 2  # multiframe layout: frames per sequence (UniVLA 6, CoT-VLA 2)
    frame_gap: int = 10  # multiframe layout: steps between frames (~1 s at 10 fps)
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class FinetuneConf:
    """Co-fine-tuning (stage ``finetune``), paper §3.4."""

    n_keyframes: int = 2  # N
    chunk_len: int = 10  # l_a
    window_stride: int = 1  # steps between the starts of consecutive training windows
    demos_per_task: Optional[int] = None  # co-fine-tune on the first k demos of each task; None: all
    lambda1: float = 0.1  # latent-motion loss weight
    lambda2: float = 0.01  # keyframe visual-token loss weight
    use_query: bool = True
    init_from_pretrain: bool = True
    curve_every: int = 0  # closed-loop learning-curve point every this many steps; 0: off
    curve_episodes_per_task: int = 2  # evaluation states per task at each curve point
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class EvalConf:
    policy: str = "checkpoint"  # a key of cowvla.stages.eval.POLICIES
    checkpoint: Optional[str] = None
    episodes_per_task: int = 20
    batch_size: int = 100
    n_videos: int = 4
    suites: list[str] = field(default_factory=lambda: list(SUITE_NAMES))
    temperature: float = 0.0
    initial_states: str = "eval"  # eval (fixed held-out seeds) | validation (for choices) | demos (seen in training)


@dataclass
class StateBCConf:
    hidden: int = 512
    depth: int = 3
    text_dim: int = 64
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class PixelBCConf:
    width: int = 32
    keypoints: int = 32
    groups: int = 8
    shift: int = 2
    hidden: int = 512
    text_dim: int = 64
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class ReferenceConf:
    """The ladder's reference policies (stages ``state_bc`` and ``pixel_bc``)."""

    rows: list[str] = field(default_factory=lambda: ["state_bc", "pixel_bc"])  # printed by `cowvla train`
    state_bc: StateBCConf = field(default_factory=StateBCConf)
    pixel_bc: PixelBCConf = field(default_factory=PixelBCConf)


@dataclass
class TrackerConf:
    kind: str = "wandb"  # wandb | none
    mode: str = "offline"  # offline | online | disabled
    project: str = "cowvla"
    entity: Optional[str] = None


@dataclass
class PathsConf:
    root: str = "outputs"
    artifacts: str = "artifacts"
    runs: str = "runs"


@dataclass
class StagesConf:
    force: list[str] = field(default_factory=list)


@dataclass
class AnalysisConf:
    """``cowvla analyze WHAT``: which artifacts and runs to read, and how much to compute."""

    out: Optional[str] = None  # output folder; None: <paths.root>/analysis/<WHAT>
    lme: Optional[str] = None  # an lme artifact folder; None: the latest VidTwin lme artifact
    n_clips: int = 200  # motion-clusters: clips of the video split, spread evenly over episodes
    k: int = 4  # motion-clusters: KMeans clusters
    length: int = 32  # motion-clusters: steps each clip's trajectory is resampled to
    n_demos: int = 16  # cross-recon / sm-recon: demos of the lme's data, spread evenly
    n_examples: int = 4  # future-frames: demo episodes, one figure row each
    ablations: Optional[list[str]] = None  # future-frames / efficiency; None: each one's default list
    sweep: Optional[str] = None  # sensitivity (None: n_la_grid) and tables (required)
    seed: int = 0  # shuffled-mask baseline, KMeans, example choice
    checkpoint: Optional[str] = None  # policy-probes: a finetune artifact folder; None: the latest one
    probe_episodes: int = 4  # policy-probes: expert episodes per task of every evaluation suite


@dataclass
class CowvlaConf:
    experiment: str = "default"
    ablation: Optional[str] = None
    preset: str = "cpu"
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda
    threads: int = 0  # torch threads per process; 0: torch's default (all cores)
    benchmark: BenchmarkConf = field(default_factory=BenchmarkConf)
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
    analysis: AnalysisConf = field(default_factory=AnalysisConf)
    # Model family configs (sizes), set by the preset; validated by each family's dataclass.
    model: Any = field(default_factory=dict)
    sweep: Any = field(default_factory=dict)


def register_schema() -> None:
    ConfigStore.instance().store(name="cowvla_schema", node=CowvlaConf)
