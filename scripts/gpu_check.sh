#!/usr/bin/env bash
# GPU check, at most 5 minutes on one GPU (issue 18): run it whenever a GPU is at hand and put
# its figures in the issue note.
#   1. `cowvla bench train` on the paper preset's decoder (width 4096, Emu3 vocabulary) at a
#      reduced layer count, bf16 autocast: step time, tokens/s, MFU against the bf16 matmul peak
#      measured in the same process, CUDA peak memory (upstream stages: 2 steps, a few episodes);
#   2. one short co-fine-tuning on the built-in benchmark at the cpu preset's sizes, on the GPU.
# Usage: scripts/gpu_check.sh [ROOT]   (LAYERS, BATCH, DEVICE, PRESET, EVAL_ENVS override the defaults;
# DEVICE=cpu PRESET=smoke is how the tests run it without a GPU.)
set -euo pipefail
ROOT=${1:-outputs/gpu_check}
LAYERS=${LAYERS:-4}
BATCH=${BATCH:-8}
DEVICE=${DEVICE:-cuda}
PRESET=${PRESET:-paper}
COWVLA=${COWVLA:-cowvla}
DATA=(benchmark.video_episodes_per_task=1 benchmark.play_episodes_per_task=1 benchmark.demos_per_task=2
      benchmark.generic_videos=2 eval.episodes_per_task=2 "paths.root=$ROOT" device="$DEVICE" tracker=none)

timeout 210 "$COWVLA" bench train --variants motion_cot --stages pretrain,finetune --steps 10 --warmup 3 --eval-envs "${EVAL_ENVS:-100}" \
  preset="$PRESET" model.vla.backbone.num_layers="$LAYERS" \
  pretrain.optim.batch_size="$BATCH" finetune.optim.batch_size="$BATCH" "${DATA[@]}"

# 200 fine-tuning steps of the main job's decoder; the chain's upstream stages at 20 steps each.
timeout 90 "$COWVLA" train ablation=motion_cot preset="${FT_PRESET:-cpu}" "${DATA[@]}" \
  tokenizer.vq.optim.steps=20 lme.optim.steps=20 pretrain.optim.steps=20 finetune.optim.steps="${FT_STEPS:-200}" \
  finetune.curve_every=0 eval.n_videos=0 reference.rows=[]
