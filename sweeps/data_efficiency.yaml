# Beyond the paper: what pre-training on action-free video buys when action-labelled demos are
# scarce. Co-fine-tunes on the first 5, 10, 25 or 100 demos of every task; data, tokenizers,
# extractor and pre-training are shared by every run (the FAST tokenizer is fitted once on all
# demos, as a universal action tokenizer would be). The 100-demo point is every demo, so it reuses
# the fine-tuning of `cowvla train +ablation=...` at the same settings.
description: "Data efficiency: success vs demos per task, without and with latent-motion pre-training"
base: ["benchmark.demos_per_task=100"]   # the largest point, whatever the preset
grid:
  ablation: [wo_la, motion_cot]
  finetune.demos_per_task: [5, 10, 25, 100]
rows: [ablation, finetune.demos_per_task]
plot: {x: finetune.demos_per_task, lines: ablation}
