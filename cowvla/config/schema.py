"""Dataclass schemas for the Hydra config tree in ``conf/``: the type of every key, not its value.

Registered in Hydra's ConfigStore as ``cowvla_schema``; ``conf/config.yaml`` lists it first in
its defaults, so every composed config is checked against these types and a misspelt key is
rejected. Values live in the YAML files only (``MISSING`` here), so there is one place to read
them. Every number says which values it may take (`limits`); `cowvla.config.compose` checks
them all before anything runs. Model families (``model.*``) carry their own dataclasses in
``cowvla/models``; the stage builders construct those and report unknown or ill-typed keys there.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Optional, get_type_hints

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, ListConfig

from cowvla.errors import UserError
from cowvla.tokenizers.text import ALPHABET

LIMITS = "limits"  # the metadata key of a number's `Limits`


@dataclass(frozen=True)
class Limits:
    """The values a number of the schema may take (each element of a list or dict of numbers)."""

    at_least: float | None = None
    above: float | None = None
    at_most: float | None = None
    below: float | None = None

    def _bounds(self) -> list[tuple[str, Callable[[float, float], bool], float]]:
        given = ((">=", operator.ge, self.at_least), (">", operator.gt, self.above),
                 ("<=", operator.le, self.at_most), ("<", operator.lt, self.below))
        return [(symbol, test, bound) for symbol, test, bound in given if bound is not None]

    def admit(self, value: float) -> bool:
        return all(test(value, bound) for _, test, bound in self._bounds())

    def __str__(self) -> str:
        return "must be " + " and ".join(f"{symbol} {bound}" for symbol, _, bound in self._bounds())


def limits(at_least: float | None = None, above: float | None = None, at_most: float | None = None,
           below: float | None = None, default: Any = MISSING) -> Any:
    """A numeric field and its `Limits`; ``limits()`` is a number that may take any value (a seed)."""
    return field(default=default, metadata={LIMITS: Limits(at_least, above, at_most, below)})


@dataclass
class OptimConf:
    """One trained stage's optimisation: AdamW, warm-up + cosine, clipping, checkpoints."""

    steps: int = limits(at_least=0)  # 0: the stage trains nothing (lme_adaptation's generic-only extractor)
    batch_size: int = limits(at_least=1)
    lr: float = limits(above=0)
    weight_decay: float = limits(at_least=0)
    warmup_steps: int = limits(at_least=0)
    grad_clip: float = limits(above=0)
    ckpt_every: int = limits(at_least=1)
    log_every: int = limits(at_least=1)


@dataclass
class BenchmarkConf:
    """The benchmark (``kind``: a key of `cowvla.benchmarks.BENCHMARKS`) and its data splits (stage ``data``).

    Keys a benchmark does not use stay null (their default here): the tabletop world generates its splits
    (``*_episodes_per_task`` ... ``clutter``); LIBERO imports them (``data.source``) and runs
    its simulator with ``views``, ``settle_steps`` and per-suite ``max_steps``; Meta-World records
    them from its scripted policies (``tasks``, ``instructions``, ``action_noise``) and renders
    ``views`` with ``shadows`` and ``offsamples``.
    """

    kind: str = MISSING
    name: str = MISSING
    image_size: int = limits(at_least=1)
    fps: int = limits(at_least=1)
    suites: list[str] = MISSING
    demos_per_task: int = limits(at_least=1)  # action-labelled demos per task (co-fine-tuning)
    task_indices: Optional[dict[str, Optional[list[int]]]] = limits(at_least=0)  # suite -> tasks used; null / a suite null or absent: all of them
    seed: int = limits()
    video_episodes_per_task: Optional[int] = limits(at_least=0, default=None)  # action-free robot video (LME and pre-training)
    play_episodes_per_task: Optional[int] = limits(at_least=0, default=None)  # extra tasks seen only in action-free video
    generic_videos: Optional[int] = limits(at_least=0, default=None)  # non-robot moving shapes (LME adaptation study)
    generic_frames: Optional[int] = limits(at_least=1, default=None)
    perturb_prob: Optional[float] = limits(at_least=0, at_most=1, default=None)  # DART-style perturbations in demos (recoveries)
    clutter: Optional[float] = limits(at_least=0, at_most=1, default=None)  # background clutter: 1 the full cluttered table, 0 a plain one
    views: Optional[list[str]] = None  # camera views of every keyframe, the main one first
    settle_steps: Optional[int] = limits(at_least=0, default=None)  # no-op steps after a reset before the policy acts
    max_steps: Optional[dict[str, int]] = limits(at_least=1, default=None)  # suite -> step limit of an episode
    tasks: Optional[dict[str, list[str]]] = None  # suite -> the simulator's task names (Meta-World)
    instructions: Optional[dict[str, str]] = None  # task name -> its instruction sentence (Meta-World)
    action_noise: Optional[float] = limits(at_least=0, default=None)  # std of the Gaussian noise on the expert's executed actions while recording
    shadows: Optional[bool] = None  # render the scene's shadow map (costly on a CPU)
    offsamples: Optional[int] = limits(at_least=0, default=None)  # multisamples of an offscreen frame (0: off)


@dataclass
class DataConf:
    """Where an imported benchmark's training data lies (``cowvla data import`` writes it)."""

    source: Optional[str] = MISSING  # a LeRobot v3.0 dataset directory; null for a generated benchmark


@dataclass
class VQStageConf:
    optim: OptimConf = field(default_factory=OptimConf)
    holdout_frames: int = limits(at_least=1)
    max_train_frames: int = limits(at_least=1)


@dataclass
class FastStageConf:
    vocab_size: int = limits(at_least=1)
    scale: float = limits(above=0)
    holdout_fraction: float = limits(at_least=0, below=1)


@dataclass
class TextStageConf:
    vocab_size: int = limits(at_least=len(ALPHABET))


@dataclass
class TokenizerConf:
    vq: VQStageConf = field(default_factory=VQStageConf)
    fast: FastStageConf = field(default_factory=FastStageConf)
    text: TextStageConf = field(default_factory=TextStageConf)


@dataclass
class LMEConf:
    """Latent motion extractor training (stage ``lme``)."""

    kind: str = MISSING  # a key of cowvla.stages.lme.EXTRACTORS
    clip_len: int = limits(at_least=2)  # f, frames per clip
    clip_stride: int = limits(at_least=1)
    generic_steps: int = limits(at_least=0)  # >0: train on the generic split first, then adapt on robot video
    disc_lr: float = limits(above=0)
    optim: OptimConf = field(default_factory=OptimConf)
    holdout_clips: int = limits(at_least=1)
    probe_clips: int = limits(at_least=0, default=0)  # VidTwin: demo clips of the z_m / z_s displacement probes (0: no probes)


@dataclass
class LAMConf:
    """Latent-action model training (stage ``lam``; LAPA / villa-X style baselines)."""

    kind: str = MISSING  # "none" or a key of cowvla.stages.lam.MODELS
    optim: OptimConf = field(default_factory=OptimConf)
    frame_gap: int = limits(at_least=1)  # steps between the clip's frames (LAPA: a pair ~0.6 s apart)
    clip_frames: int = limits(at_least=2)  # villa-X transitions per clip


@dataclass
class PretrainConf:
    """VLA pre-training (stage ``pretrain``), paper §3.3: ``[T, v1, Q, vf]``."""

    enabled: bool = MISSING
    layout: str = MISSING  # a key of cowvla.stages.pretrain.LAYOUTS
    target: str = MISSING  # what the query regresses: a key of cowvla.stages.latents.TARGETS, or "none"
    use_v1: bool = MISSING  # CE on v1 tokens
    use_vf: bool = MISSING  # CE on vf tokens ("motion & cot"); False is the "motion" variant
    latent_weight: float = limits(at_least=0)
    clip_len: int = limits(at_least=2)  # f
    window_stride: int = limits(at_least=1)  # steps between the starts of consecutive pre-training clips
    n_frames: int = limits(at_least=2)  # multiframe layout: frames per sequence (UniVLA 6, CoT-VLA 2)
    frame_gap: int = limits(at_least=1)  # multiframe layout: steps between frames (~1 s at 10 fps)
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class FinetuneConf:
    """Co-fine-tuning (stage ``finetune``), paper §3.4."""

    n_keyframes: int = limits(at_least=1)  # N
    chunk_len: int = limits(at_least=1)  # l_a
    window_stride: int = limits(at_least=1)  # steps between the starts of consecutive training windows
    demos_per_task: Optional[int] = limits(at_least=1)  # co-fine-tune on the first k demos of each task; null: all
    lambda1: float = limits(at_least=0)  # latent-motion loss weight
    lambda2: float = limits(at_least=0)  # keyframe visual-token loss weight
    chunk_regression_weight: float = limits(at_least=0)  # auxiliary L1 of each chunk regressed at its boa; 0: off (paper)
    image_shift: int = limits(at_least=0)  # random translation (pixels) of the stem's observed images in training; 0: off
    use_query: bool = MISSING
    init_from_pretrain: bool = MISSING
    curve_every: int = limits(at_least=0)  # closed-loop learning-curve point every this many steps; 0: off
    curve_episodes_per_task: int = limits(at_least=1)  # evaluation states per task at each curve point
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class EvalConf:
    policy: str = MISSING  # a key of cowvla.stages.eval.POLICIES
    checkpoint: Optional[str] = MISSING
    remote: Optional[str] = MISSING  # ws://HOST:PORT of a `cowvla serve`, for policy=remote
    episodes_per_task: int = limits(at_least=1)
    batch_size: int = limits(at_least=1)
    n_videos: int = limits(at_least=0)
    suites: list[str] = MISSING
    temperature: float = limits(at_least=0)
    initial_states: str = MISSING  # eval (fixed held-out seeds) | validation (for choices) | demos (seen in training)


@dataclass
class StateBCConf:
    encoder: str = MISSING  # mlp | entities
    hidden: int = limits(at_least=1)
    depth: int = limits(at_least=1)
    text_dim: int = limits(at_least=1)
    entity_dim: int = limits(at_least=1)
    entity_layers: int = limits(at_least=1)
    entity_heads: int = limits(at_least=1)
    optim: OptimConf = field(default_factory=OptimConf)


@dataclass
class PixelBCConf:
    width: int = limits(at_least=1)
    keypoints: int = limits(at_least=1)
    groups: int = limits(at_least=1)
    shift: int = limits(at_least=0)
    hidden: int = limits(at_least=1)
    text_dim: int = limits(at_least=1)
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
    concurrent_stages: bool = MISSING  # independent stages side by side on the CPU (cowvla.stages.scheduler)
    env_workers: int = limits(at_least=1)  # processes recording a simulator benchmark's episodes (Meta-World; 1: in this one)


@dataclass
class ArtifactsConf:
    verify: str = MISSING  # size | full: what reusing an artifact checks (cowvla.artifacts.VERIFY_LEVELS)
    on_damage: str = MISSING  # error | rebuild (cowvla.artifacts.DAMAGE_POLICIES)


@dataclass
class AnalysisConf:
    """``cowvla analyze WHAT``: which artifacts and runs to read, and how much to compute."""

    out: Optional[str] = MISSING  # output folder; None: <paths.root>/analysis/<WHAT>
    lme: Optional[str] = MISSING  # an lme artifact folder; None: the latest VidTwin lme artifact
    n_clips: int = limits(at_least=1)  # motion-clusters: clips of the video split, spread evenly over episodes
    k: int = limits(at_least=1)  # motion-clusters: KMeans clusters
    length: int = limits(at_least=2)  # motion-clusters: steps each clip's trajectory is resampled to
    n_demos: int = limits(at_least=1)  # cross-recon / sm-recon: demos of the lme's data, spread evenly
    n_examples: int = limits(at_least=1)  # future-frames: demo episodes, one figure row each
    ablations: Optional[list[str]] = MISSING  # future-frames / efficiency; None: each one's default list
    sweep: Optional[str] = MISSING  # sensitivity (None: n_la_grid) and tables (required)
    seed: int = limits()  # shuffled-mask baseline, KMeans, example choice
    checkpoint: Optional[str] = MISSING  # policy-probes: a finetune artifact folder; None: the latest one
    probe_episodes: int = limits(at_least=1)  # policy-probes: expert episodes per task of every evaluation suite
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
    seed: int = limits()
    device: str = MISSING  # auto | cpu | cuda
    threads: int = limits(at_least=0)  # torch threads per process; 0: torch's default (all cores)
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


def check_limits(cfg: Any, schema: type = CowvlaConf, prefix: str = "") -> None:
    """Raise `UserError` naming the first number of ``cfg`` outside its field's `Limits`."""
    hints = get_type_hints(schema)
    for spec in fields(schema):
        key, value = f"{prefix}{spec.name}", cfg.get(spec.name)
        if is_dataclass(hints[spec.name]):
            check_limits(value, hints[spec.name], f"{key}.")
        elif LIMITS in spec.metadata:
            for where, number in _numbers(key, value):
                if not spec.metadata[LIMITS].admit(number):
                    raise UserError(f"{where}={number}: {spec.metadata[LIMITS]}")


def _numbers(key: str, value: Any):
    """``(key, number)`` of a number, or of each number in a list or dict of them (None skipped)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        yield key, value
    elif isinstance(value, (Mapping, DictConfig)):
        for k, v in value.items():
            yield from _numbers(f"{key}.{k}", v)
    elif isinstance(value, (Sequence, ListConfig)) and not isinstance(value, str):
        for i, v in enumerate(value):
            yield from _numbers(f"{key}[{i}]", v)
