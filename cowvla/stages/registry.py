"""The pipeline's stages, in order, with what each reads and which config it hashes.

    data ─┬─► vq ───────────────────────┐
          ├─► fast ─────────────────────┤
          ├─► lme ──► latents/pretrain ─┼─► pretrain ─► finetune ─► eval
          │      └──► latents/finetune ─┤
          ├─► lam ──────────────────────┘                          ▲
          └─► state_bc, pixel_bc (the ladder's reference policies) ─┘ (eval.policy=state_bc|pixel_bc)

A key of ``STAGES`` is a node of the graph; ``Stage.name`` is the stage it runs (its artifact
folder, its W&B job type, what ``stages.force`` names). The ``latents`` stage has one node per
consumer, and a consumer reads it as its input ``latents``. A new stage is one module with
``inputs``/``config_slice``/``build``/``VERSION`` and one entry here.

Config values that pick an implementation are checked against the registry that dispatches on
them (`CHOICES`), and what each entry needs of the rest of the config is checked from the entry
(`check_config`, called by `cowvla.config.compose` before anything runs), so a new pre-training
layout, latent target, extractor, latent-action model or evaluation policy is one registry entry.
"""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from cowvla.errors import UserError
from cowvla.stages import data, eval as eval_stage, fast, finetune, lam, latents, lme, pretrain, reference_bc, vq
from cowvla.stages.base import Stage, plain

STAGES: dict[str, Stage] = {
    "data": Stage("data", lambda cfg: [], data.config_slice, data.build, data.VERSION),
    "vq": Stage("vq", lambda cfg: ["data"], vq.config_slice, vq.build, vq.VERSION),
    "fast": Stage("fast", lambda cfg: ["data"], fast.config_slice, fast.build, fast.VERSION),
    "lme": Stage("lme", lambda cfg: ["data"], lme.config_slice, lme.build, lme.VERSION),
    "lam": Stage("lam", lambda cfg: ["data"], lam.config_slice, lam.build, lam.VERSION,
                  enabled=lambda cfg: cfg.lam.kind != lam.NONE),
    latents.node("pretrain"): latents.stage_for(pretrain),
    "pretrain": Stage("pretrain", pretrain.inputs, pretrain.config_slice, pretrain.build, pretrain.VERSION,
                      enabled=lambda cfg: cfg.pretrain.enabled, distributed=True),
    latents.node("finetune"): latents.stage_for(finetune),
    "finetune": Stage("finetune", finetune.inputs, finetune.config_slice, finetune.build, finetune.VERSION,
                       distributed=True),
    "state_bc": Stage("state_bc", reference_bc.inputs, reference_bc.config_slice("state_bc"), reference_bc.build_state_bc,
                       reference_bc.VERSION),
    "pixel_bc": Stage("pixel_bc", reference_bc.inputs, reference_bc.config_slice("pixel_bc"), reference_bc.build_pixel_bc,
                       reference_bc.VERSION),
    "eval": Stage("eval", eval_stage.inputs, eval_stage.config_slice, eval_stage.build, eval_stage.VERSION),
}
STAGE_ORDER = tuple(STAGES)  # dependency order: every node comes after its inputs
STAGE_NAMES = tuple(dict.fromkeys(stage.name for stage in STAGES.values()))

# config key -> the names it may take: each registry's own keys (plus "none" where allowed)
CHOICES: dict[str, tuple[str, ...]] = {
    "pretrain.layout": tuple(pretrain.LAYOUTS),
    "pretrain.target": (*latents.TARGETS, latents.NO_TARGET),
    "lme.kind": tuple(lme.EXTRACTORS),
    "lam.kind": (lam.NONE, *lam.MODELS),
    "eval.policy": tuple(eval_stage.POLICIES),
}


def check_config(cfg: DictConfig) -> None:
    """Raise UserError (one line) for a config the stages cannot run: a value no registry
    implements, an unknown stage to force, or what the chosen entries need missing."""
    for key, allowed in CHOICES.items():
        value = OmegaConf.select(cfg, key)
        if value not in allowed:
            raise UserError(f"{key}={value}: expected one of {', '.join(allowed)}")
    unknown = [s for s in cfg.stages.force if s not in STAGE_NAMES and s not in STAGES]
    if unknown:
        raise UserError(f"stages.force: unknown stage(s) {unknown}; expected some of {list(STAGE_NAMES)}")
    pre = cfg.pretrain
    needs = pretrain.LAYOUTS[pre.layout].needs
    if needs and not STAGES[needs].enabled(cfg):
        options = [f"{needs}={name}" for name in CHOICES.get(f"{needs}.kind", ()) if name != lam.NONE]
        raise UserError(f"pretrain.layout={pre.layout} needs {' or '.join(options) or f'the {needs} stage'}")
    if pre.target != latents.NO_TARGET and cfg.lme.kind != latents.TARGETS[pre.target].extractor:
        raise UserError(f"pretrain.target={pre.target} needs lme={latents.TARGETS[pre.target].extractor}")
    # The chosen models' own config classes check their sizes (as their stages will build them).
    models = {"lme": lme.EXTRACTORS[cfg.lme.kind].config}
    if cfg.lam.kind != lam.NONE:
        models["lam"] = lam.MODELS[cfg.lam.kind].config
    for group, config_class in models.items():
        kind = cfg[group].kind
        try:
            config_class(**plain(cfg.model[kind]))
        except (TypeError, ValueError) as exc:
            raise UserError(f"model.{kind} ({group}={kind}): {exc}") from None
