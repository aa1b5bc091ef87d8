"""The pipeline's stages, in order, with what each reads and which config it hashes.

    data ─┬─► vq ───────────────────────┐
          ├─► fast ─────────────────────┤
          ├─► lme ──► latents/pretrain ─┼─► pretrain ─► finetune ─► eval
          │      └──► latents/finetune ─┤
          └─► lam ──────────────────────┘

A key of ``STAGES`` is a node of the graph; ``Stage.name`` is the stage it runs (its artifact
folder, its W&B job type, what ``stages.force`` names). The ``latents`` stage has one node per
consumer, and a consumer reads it as its input ``latents``. A new stage is one module with
``inputs``/``config_slice``/``build`` and one entry here.
"""

from __future__ import annotations

from cowvla.stages import data, eval as eval_stage, fast, finetune, lam, latents, lme, pretrain, vq
from cowvla.stages.base import Stage

STAGES: dict[str, Stage] = {
    "data": Stage("data", lambda cfg: [], data.config_slice, data.build),
    "vq": Stage("vq", lambda cfg: ["data"], vq.config_slice, vq.build),
    "fast": Stage("fast", lambda cfg: ["data"], fast.config_slice, fast.build),
    "lme": Stage("lme", lambda cfg: ["data"], lme.config_slice, lme.build),
    "lam": Stage("lam", lambda cfg: ["data"], lam.config_slice, lam.build, enabled=lambda cfg: cfg.lam.kind != "none"),
    latents.node("pretrain"): latents.stage_for(pretrain),
    "pretrain": Stage("pretrain", pretrain.inputs, pretrain.config_slice, pretrain.build,
                      enabled=lambda cfg: cfg.pretrain.enabled),
    latents.node("finetune"): latents.stage_for(finetune),
    "finetune": Stage("finetune", finetune.inputs, finetune.config_slice, finetune.build),
    "eval": Stage("eval", eval_stage.inputs, eval_stage.config_slice, eval_stage.build),
}
STAGE_ORDER = tuple(STAGES)  # dependency order: every node comes after its inputs
STAGE_NAMES = tuple(dict.fromkeys(stage.name for stage in STAGES.values()))
