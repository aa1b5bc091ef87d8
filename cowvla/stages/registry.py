"""The pipeline's stages, in order, with what each reads and which config it hashes.

    data ─┬─► vq ───┐
          ├─► fast ─┤
          ├─► lme ──┼─► pretrain ─► finetune ─► eval
          ├─► lam ──┘                            ▲
          └─► state_bc, pixel_bc (reference) ────┘  (eval.policy=state_bc|pixel_bc)
"""

from __future__ import annotations

from cowvla.stages import data, eval as eval_stage, fast, finetune, lam, lme, pretrain, reference_bc, vq
from cowvla.stages.base import Stage

STAGE_ORDER = ("data", "vq", "fast", "lme", "lam", "pretrain", "finetune", "state_bc", "pixel_bc", "eval")

STAGES: dict[str, Stage] = {
    "data": Stage("data", lambda cfg: [], data.config_slice, data.build),
    "vq": Stage("vq", lambda cfg: ["data"], vq.config_slice, vq.build),
    "fast": Stage("fast", lambda cfg: ["data"], fast.config_slice, fast.build),
    "lme": Stage("lme", lambda cfg: ["data"], lme.config_slice, lme.build),
    "lam": Stage("lam", lambda cfg: ["data"], lam.config_slice, lam.build, enabled=lambda cfg: cfg.lam.kind != "none"),
    "pretrain": Stage("pretrain", pretrain.inputs, pretrain.config_slice, pretrain.build,
                      enabled=lambda cfg: cfg.pretrain.enabled),
    "finetune": Stage("finetune", finetune.inputs, finetune.config_slice, finetune.build),
    "state_bc": Stage("state_bc", reference_bc.inputs, reference_bc.config_slice("state_bc"), reference_bc.build_state_bc),
    "pixel_bc": Stage("pixel_bc", reference_bc.inputs, reference_bc.config_slice("pixel_bc"), reference_bc.build_pixel_bc),
    "eval": Stage("eval", eval_stage.inputs, eval_stage.config_slice, eval_stage.build),
}
