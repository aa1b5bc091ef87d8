"""``cowvla bench lme``: the extractor's training step under the configured loss and under other
settings, side by side in one process.

    cowvla bench lme [--steps N] [--warmup W] [--compare KEY=VALUE[,KEY=VALUE]]... [OVERRIDES]

The first setting is the composed config; each ``--compare`` adds one more, its overrides on top
of the first. Every setting builds the extractor and its VAE loss from fresh weights and runs
`cowvla.training.loop.train` as the ``lme`` stage does, on the same random clips of the stage's
shape (``lme.optim.batch_size`` clips of ``lme.clip_len`` frames): a step's cost depends on the
clip's shape, not on its pixels. So that the timed steps are the ones a stage pays once its
adversary counts, the discriminator (when ``model.vae_loss.gan_weight > 0``) trains from the first
step. A setting with ``model.vae_loss.perceptual_weight > 0`` and no local LPIPS files is timed
with untrained LPIPS weights (VGG16's cost does not depend on its weights) and says so.

Per setting: the median step after W warm-up steps, clips/s, the step's cost against the first
setting, and the minutes ``lme.optim.steps`` such steps take.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from cowvla.config.compose import compose
from cowvla.errors import UserError
from cowvla.models.lme.config import VAELossConfig
from cowvla.models.lme.losses import VAELoss
from cowvla.models.lme.lpips import LPIPS
from cowvla.stages.base import plain
from cowvla.stages.lme import CLIP, VAETraining, build_extractor
from cowvla.tracking import start_run
from cowvla.training import throughput
from cowvla.training.loop import Adversary, pick_device, train

FLAGS = {"--steps": "timed steps, an integer >= 1", "--warmup": "warm-up steps, an integer >= 0",
         "--compare": "KEY=VALUE overrides, comma-separated (one setting per --compare)"}


def parse(args: list[str]) -> tuple[dict, list[str]]:
    """``(options, overrides)`` from the command line; UserError naming the flag on bad input."""
    opts: dict = {"steps": 5, "warmup": 3, "compare": []}  # the first steps pay one-time set-up
    overrides, i = [], 0
    while i < len(args):
        arg = args[i]
        if arg in FLAGS:
            if i + 1 >= len(args):
                raise UserError(f"bench lme {arg}: expected {FLAGS[arg]} after it")
            value = args[i + 1]
            if arg == "--compare":
                if not all("=" in v for v in value.split(",")):
                    raise UserError(f"bench lme --compare={value}: expected {FLAGS[arg]}")
                opts["compare"].append(value)
            else:
                low = 1 if arg == "--steps" else 0
                if not value.isdigit() or int(value) < low:
                    raise UserError(f"bench lme {arg}={value}: expected {FLAGS[arg]}")
                opts[arg[2:]] = int(value)
            i += 1
        else:
            overrides.append(arg)
        i += 1
    return opts, overrides


def untrained_lpips_files(folder: Path) -> tuple[Path, Path]:
    """LPIPS files (torchvision's vgg16 keys, the lpips package's head keys) holding untrained weights."""
    folder.mkdir(parents=True, exist_ok=True)
    state = LPIPS().state_dict()
    vgg, lin = folder / "vgg16_untrained.pth", folder / "lpips_lin_untrained.pth"
    torch.save({k: v for k, v in state.items() if k.startswith("features.")}, vgg)
    # "lins.3.weight" -> "lin3.model.1.weight"
    torch.save({f"lin{k.split('.')[1]}.model.1.weight": v for k, v in state.items() if k.startswith("lins.")}, lin)
    return vgg, lin


def _loss(cfg: DictConfig, scratch: Path) -> tuple[VAELoss, str]:
    """The setting's VAE loss, and where its LPIPS weights came from."""
    loss_cfg = {**plain(cfg.model.vae_loss), "disc_start": 0}
    weights = "none"
    if loss_cfg["perceptual_weight"] > 0:
        weights = "local files"
        if not (loss_cfg["lpips_vgg_path"] and loss_cfg["lpips_lin_path"]):
            vgg, lin = untrained_lpips_files(scratch / "lpips")
            loss_cfg.update(lpips_vgg_path=str(vgg), lpips_lin_path=str(lin))
            weights = "untrained (timing only)"
    return VAELoss(VAELossConfig(**loss_cfg)), weights


def measure(cfg: DictConfig, pool: torch.Tensor, steps: int, warmup: int, work: Path) -> dict:
    """One setting: its extractor and loss from fresh weights, trained for ``steps`` steps on
    batches drawn from ``pool`` (clips) as the stage draws them."""
    loss, lpips_weights = _loss(cfg, work)
    training = VAETraining(build_extractor(cfg), loss)
    optim = OmegaConf.merge(cfg.lme.optim, {"steps": steps, "ckpt_every": steps + 1})
    adversary = (Adversary(loss.discriminator, training.discriminator_losses, cfg.lme.disc_lr)
                 if loss.discriminator is not None else None)
    local = OmegaConf.merge(cfg, {"tracker": {"kind": "none", "mode": "disabled"}})
    device = pick_device(cfg.device)
    with start_run(local, "lme", "bench", work / "runs") as run:
        result = train(training, lambda draw: {CLIP: pool[draw.indices]}, len(pool), optim, work / "train", run,
                       seed=cfg.seed, perf=cfg.perf, device=device, adversary=adversary, desc="bench lme")
    step = throughput.median_after(result.step_seconds, warmup)
    return {"step_s": step, "clips_per_s": cfg.lme.optim.batch_size / step, "stage_steps": cfg.lme.optim.steps,
            "stage_minutes": cfg.lme.optim.steps * step / 60, "lpips_weights": lpips_weights,
            "discriminator": loss.discriminator is not None}


def bench_lme_command(args: list[str]) -> dict:
    opts, overrides = parse(args)
    settings = {"configured": compose(overrides)}
    for extra in opts["compare"]:
        settings[extra] = compose([*overrides, *extra.split(",")])  # a bad override ends here, before any timing
    base = settings["configured"]
    if base.lme.kind != "vidtwin":
        raise UserError(f"lme={base.lme.kind}: bench lme times the VidTwin extractor (lme=vidtwin)")
    if base.threads > 0:
        torch.set_num_threads(base.threads)
    shapes = {(s.lme.optim.batch_size, s.lme.clip_len, s.model.vidtwin.image_size) for s in settings.values()}
    if len(shapes) > 1:
        raise UserError("bench lme --compare: every setting must keep the clip's shape; got (batch, frames, size) "
                        f"{sorted(shapes)}")
    batch, frames, size = shapes.pop()
    generator = torch.Generator().manual_seed(base.seed)
    pool = torch.rand(2 * batch, 3, frames, size, size, generator=generator) * 2 - 1  # clips in [-1, 1]
    rows = []
    with tempfile.TemporaryDirectory(prefix="cowvla-bench-lme-") as scratch:
        for i, (name, cfg) in enumerate(settings.items()):
            rows.append({"setting": name, **measure(cfg, pool, opts["warmup"] + opts["steps"], opts["warmup"],
                                                    Path(scratch) / str(i))})
    for row in rows:
        row["step_cost"] = row["step_s"] / rows[0]["step_s"]
    return {"rows": rows, "clip_shape": [batch, 3, frames, size, size],
            "options": opts, "overrides": overrides, "preset": base.preset, "device": str(pick_device(base.device)),
            "torch_threads": torch.get_num_threads(), "created": time.strftime("%Y-%m-%dT%H:%M:%S")}
