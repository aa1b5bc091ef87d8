"""Every key of every composed preset is read by some code path, so a key that no code reads (as
``model.lapa.frame_gap`` once was: hashed into the lam key, read by nothing) fails here.

The keys that reach a model through its config dataclass (``model.<family>``, and the reference
policies' ``reference.state_bc`` / ``reference.pixel_bc`` less their ``optim``) are checked in the
fast tier, against the model's code. A read is recorded where it is a use. The dataclass is built
from the preset's section as the stage builds it; the model gets a copy that records which of its
fields are read, and is built and run through what its stage runs (training losses, encoding). Checking the keys
against the dataclass's fields would not do: frame_gap was a field. Recording reads of the
composed DictConfig would not do either: hashing a slice (``plain(cfg.model.lapa)``) and
``LAPAConfig(**section)`` read every key. Reads by `dataclasses` itself (``asdict`` when saving)
are not counted, and a key that only a branch these runs do not take reads shows up as unread:
give that branch a run in `RUNS`.

The other keys (typed by `cowvla.config.schema`) are checked in the slow tier: smoke chains of
`cowvla train` and of the ablations that reach every stage run with each read of a config node
by our code recorded (`OmegaConf.to_container`, which hashing uses, reads through no recorded
method, and the checks of `compose` and of the registries do not count as uses).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import DictConfig, OmegaConf
from transformers import LlamaConfig, LlamaForCausalLM

from cowvla.artifacts import artifact_key
from cowvla.benchmarks import get_benchmark
from cowvla.commands import train as train_command
from cowvla.commands.bench_lme import untrained_lpips_files
from cowvla.config.compose import compose, group_options
from cowvla.models.lam import FRAMES, LAPA, LAPAConfig, VillaX, VillaXConfig
from cowvla.models.lme import LatentMotionExtractor, WanVAE
from cowvla.models.lme.losses import VAELoss
from cowvla.models.reference import PixelBC, PixelBCConfig, StateBC, StateBCConfig
from cowvla.models.vla import VLADecoder, build_finetune, collate
from cowvla.models.vq.model import IMAGES, VisualTokenizer
from cowvla.stages import lme as lme_stage
from cowvla.stages.base import plain
from cowvla.stages.pipeline import run_pipeline
from cowvla.tokenizers.vocab import VocabLayout
from tests.presets import lme_config, model_section, vae_loss_config, vla_config, vq_config, wan_config


def watched(config, reads: set[str], prefix: str = ""):
    """A copy of dataclass ``config`` that adds the name of each field read from it to ``reads``
    (a nested config dataclass as ``backbone.hidden_size``), unless `dataclasses` reads it."""
    names = {f.name for f in dataclasses.fields(config)}

    def __getattribute__(self, name):
        if self is copy and name in names and sys._getframe(1).f_globals.get("__name__") != "dataclasses":
            reads.add(prefix + name)
        return object.__getattribute__(self, name)

    copy = object.__new__(type(type(config).__name__, (type(config),), {"__getattribute__": __getattribute__}))
    for name in names:
        value = getattr(config, name)
        nested = dataclasses.is_dataclass(value) and not isinstance(value, type)
        object.__setattr__(copy, name, watched(value, reads, f"{prefix}{name}.") if nested else value)
    return copy


def _images(config, *lead: int) -> torch.Tensor:
    return torch.rand(*lead, 3, config.image_size, config.image_size) * 2 - 1


def _clip(config) -> torch.Tensor:  # (B, 3, f, H, W)
    return _images(config, 2, config.num_frames).movedim(1, 2)


def _vq(config, model_config) -> None:
    model = VisualTokenizer(model_config).train()
    images = _images(config, 2)
    model.training_losses({IMAGES: images}, step=0)
    model.eval().decode_ids(model.encode_ids(images))


def _vidtwin(config, model_config) -> None:
    model = LatentMotionExtractor(model_config).train()
    clip = _clip(config)
    model(clip)
    model.eval()
    model.z_m(model.encode(clip))
    model.swap_effects(clip)


def _wan(config, model_config) -> None:
    model = WanVAE(model_config).train()
    clip = _clip(config)
    model(clip)
    model.eval().z(model.encode(clip))


def _vae_loss(config, model_config) -> None:
    extractor = LatentMotionExtractor(lme_config("smoke"))
    clip = _clip(extractor.config)
    loss, out = VAELoss(model_config), extractor(clip)
    loss.generator_loss(clip, out, step=0, last_layer=extractor.last_layer())
    if loss.discriminator is not None:
        loss.discriminator_loss(clip, out, step=0)


def _lapa(config, model_config) -> None:
    model = LAPA(model_config).train()
    frames = _images(config, 2, 2)
    model.training_losses({FRAMES: frames}, step=0)
    model.eval().encode_ids(frames[:, 0], frames[:, -1])


def _villa_x(config, model_config) -> None:
    model = VillaX(model_config).train()
    frames = _images(config, 2, 4)
    model.training_losses({FRAMES: frames}, step=0)
    model.eval().encode_ids(frames.movedim(1, 2))


def _vla(config, model_config) -> None:
    layout = VocabLayout(text_size=20, visual_size=64, action_size=30)
    model = VLADecoder(model_config, layout).train()
    rng = np.random.default_rng(0)
    frames = lambda: [rng.integers(0, 64, size=config.image_tokens) for _ in range(2)]  # noqa: E731
    sequences = [build_finetune(rng.integers(0, 20, size=3), frames(), [rng.integers(0, 30, size=4)] * 2, layout)
                 for _ in range(2)]
    batch = collate(sequences, layout, [rng.standard_normal(config.latent_dim).astype(np.float32)] * 2)
    batch["images"] = _images(config, 2, 2)  # the two keyframes each sequence observes
    batch["chunk_target"] = torch.rand(2, 2, config.chunk_dim)
    model(batch)


def _state_bc(config, model_config) -> None:
    model = StateBC(model_config).train()
    model(torch.rand(2, config.state_dim), torch.randint(0, config.text_vocab, (2, 5)))


def _pixel_bc(config, model_config) -> None:
    model = PixelBC(model_config).train()
    model(model.augment(_images(config, 2)), torch.randint(0, config.text_vocab, (2, 5)))


def _reference(kind: str):
    """The smoke preset's ``reference.<kind>`` as its stage builds the policy's config (tabletop)."""
    cfg = compose(["preset=smoke"])
    benchmark = get_benchmark(cfg.benchmark)
    section = {k: v for k, v in OmegaConf.to_container(cfg.reference[kind]).items() if k != "optim"}
    policy = {"chunk_len": cfg.finetune.chunk_len, "action_dim": benchmark.action_dim, "text_vocab": 32}
    if kind == "pixel_bc":
        return PixelBCConfig(**policy, image_size=cfg.benchmark.image_size, **section)
    segments = [[slots, width] for _, slots, width in benchmark.state_segments]
    return StateBCConfig(**policy, state_dim=sum(s * w for s, w in segments), segments=segments, **section)


def _checkpoint(folder: Path) -> str:
    LlamaForCausalLM(LlamaConfig(vocab_size=50, hidden_size=32, num_hidden_layers=1, num_attention_heads=2,
                                 num_key_value_heads=2, intermediate_size=64)).save_pretrained(folder)
    return str(folder)


def _lpips(folder: Path) -> dict:
    vgg, lin = untrained_lpips_files(folder)
    return {"perceptual_weight": 0.05, "lpips_vgg_path": str(vgg), "lpips_lin_path": str(lin)}


# config section -> its runs: (its dataclass at smoke size, given a scratch folder; what its stage
# does with it). Several runs: their reads add up, one run per branch that reads a key.
STAGE_SET = {"latent_dim": 16, "latent_weight": 1.0, "chunk_dim": 8, "chunk_weight": 1.0}  # what the VLA stages set
RUNS: dict[str, list[tuple[Callable[[Path], object], Callable]]] = {
    "model.vq": [(lambda tmp: vq_config("smoke"), _vq)],
    "model.vidtwin": [(lambda tmp: lme_config("smoke"), _vidtwin)],
    "model.wan": [(lambda tmp: wan_config("smoke"), _wan)],
    "model.vae_loss": [(lambda tmp: vae_loss_config("smoke"), _vae_loss),  # the PatchGAN's terms
                       (lambda tmp: vae_loss_config("smoke", **_lpips(tmp)), _vae_loss)],  # the perceptual term
    "model.lapa": [(lambda tmp: LAPAConfig(**model_section("lapa", "smoke")), _lapa)],
    "model.villa_x": [(lambda tmp: VillaXConfig(**model_section("villa_x", "smoke")), _villa_x)],
    "model.vla": [(lambda tmp: vla_config("smoke", **STAGE_SET), _vla),  # the conv stem, the cell embedding
                  (lambda tmp: vla_config("smoke", **STAGE_SET,  # a backbone loaded from a checkpoint
                                          backbone={**model_section("vla", "smoke")["backbone"],
                                                    "pretrained": _checkpoint(tmp)}), _vla)],
    "reference.state_bc": [(lambda tmp: _reference("state_bc"), _state_bc)],
    "reference.pixel_bc": [(lambda tmp: _reference("pixel_bc"), _pixel_bc)],
}
THROUGH_DATACLASSES = tuple(f"{section}." for section in RUNS)  # their optim is the training loop's


@pytest.fixture(scope="module")
def reads(tmp_path_factory) -> dict[str, set[str]]:
    """Section -> the fields its runs read."""
    out: dict[str, set[str]] = {}
    for section, runs in RUNS.items():
        out[section] = set()
        for i, (make, run) in enumerate(runs):
            torch.manual_seed(0)
            config = make(tmp_path_factory.mktemp(f"{section}{i}"))
            grad = torch.enable_grad() if section == "model.vae_loss" else torch.no_grad()  # the GAN's adaptive weight
            with grad:
                run(config, watched(config, out[section]))
    return out


def _leaf_keys(node: dict, prefix: str = "") -> list[str]:
    return [key for name, value in node.items()
            for key in (_leaf_keys(value, f"{prefix}{name}.") if isinstance(value, dict) else [prefix + name])]


@pytest.mark.parametrize("preset", group_options("preset"))
def test_every_key_a_model_config_takes_is_read_by_the_model(preset, reads):
    cfg = compose([f"preset={preset}"])
    assert {f"model.{family}" for family in cfg.model} == {s for s in RUNS if s.startswith("model.")}  # new: add runs
    unread = []
    for section in RUNS:
        node = OmegaConf.to_container(OmegaConf.select(cfg, section), resolve=True)
        unread += [f"{section}.{key}" for key in _leaf_keys(node)
                   if key not in reads[section] and not key.startswith("optim.")]
    assert not unread, f"preset={preset}: no code reads {sorted(unread)}"


def test_a_field_no_code_reads_is_caught_and_saving_reads_nothing():
    @dataclasses.dataclass
    class WithDeadField(LAPAConfig):
        frame_gap: float = 0.6  # the dead key this test was written for

    seen: set[str] = set()
    config = WithDeadField(**model_section("lapa", "smoke"))
    copy = watched(config, seen)
    dataclasses.asdict(copy)  # what save_pretrained does
    assert seen == set()
    _lapa(config, copy)
    assert {"width", "n_tokens", "vq_decay", "commitment_weight"} <= seen and "frame_gap" not in seen


# Reads that check a value rather than use it.
CHECKS = ("omegaconf", "hydra", "cowvla.config.compose", "cowvla.stages.registry")
# Keys no command of these chains reads, and what does read them.
ELSEWHERE = {
    "analysis.": "cowvla analyze (tests/analysis)",
    "figures.": "cowvla analyze efficiency (tests/analysis/test_efficiency.py)",
    "benchmark.views": "the LIBERO benchmark (tests/stages/test_libero_chain.py)",
    "benchmark.settle_steps": "the LIBERO simulator (tests/benchmarks/test_libero_sim.py)",
    "benchmark.max_steps": "the LIBERO simulator (tests/benchmarks/test_libero_sim.py)",
}


def _record_reads(monkeypatch, reads: set[str]) -> None:
    """Add the full key of every config node our code reads (attribute, item or ``get``) to ``reads``."""
    for method in ("__getattr__", "__getitem__", "get"):
        original = getattr(DictConfig, method)

        def read(self, key, *args, _original=original, **kwargs):
            if isinstance(key, str) and not sys._getframe(1).f_globals.get("__name__", "").startswith(CHECKS):
                reads.add(self._get_full_key(key))
            return _original(self, key, *args, **kwargs)

        monkeypatch.setattr(DictConfig, method, read)


def _schema_keys(node: DictConfig, prefix: str = "") -> list[str]:
    """The keys the schema types: a node typed by one of its dataclasses is walked into, any
    other value (a dict-valued key included) is one key."""
    keys = []
    for name in node.keys():
        child = node._get_node(name)
        if isinstance(child, DictConfig) and dataclasses.is_dataclass(OmegaConf.get_type(child)):
            keys += _schema_keys(child, f"{prefix}{name}.")
        else:
            keys.append(prefix + name)
    return keys


def test_the_recorder_sees_a_use_and_not_a_hash(monkeypatch):
    cfg = compose(["preset=smoke"])
    lme = cfg.lme
    reads: set[str] = set()
    _record_reads(monkeypatch, reads)
    artifact_key("lme", {"lme": plain(lme)}, {}, lme_stage.VERSION)  # what the lme stage's key hashes: every key of the group
    assert reads == set()
    assert lme.disc_lr > 0 and lme.optim.get("steps") > 0
    assert reads == {"lme.disc_lr", "lme.optim", "lme.optim.steps"}


@pytest.mark.slow
def test_every_other_key_is_read_by_the_smoke_chains(tmp_path, monkeypatch):
    common = ["preset=smoke", f"paths.root={tmp_path}", "device=cpu", "threads=1"]
    reads: set[str] = set()
    _record_reads(monkeypatch, reads)
    # The train command: the main chain, its baselines and reference policies, the W&B tracker.
    assert train_command.run([*common, "tracker=wandb_offline"]) == 0
    # Every pre-training layout, extractor and latent-action model.
    for ablation in ("lapa_style", "villa_x_style", "wan_latent", "univla_style", "wo_la"):
        run_pipeline(compose([*common, "tracker=none", f"ablation={ablation}"]), target="eval", log=lambda line: None)
    monkeypatch.undo()
    for preset in group_options("preset"):
        keys = [k for k in _schema_keys(compose([f"preset={preset}"]))  # less the fast test's keys
                if k != "model" and not (k.startswith(THROUGH_DATACLASSES) and ".optim." not in k)]
        unread = sorted(k for k in keys if k not in reads and not k.startswith(tuple(ELSEWHERE)))
        assert not unread, f"preset={preset}: no code path of the smoke chains reads {unread}"
