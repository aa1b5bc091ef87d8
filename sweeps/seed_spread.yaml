# How far a rerun lands: two rows of the ablation table, each under three seeds. The seed drives
# every trained stage (VQ, extractor, pre-training, fine-tuning) and the fine-tuning batches; the
# data and the evaluation states are the same for every run. `cowvla analyze tables` pools each
# row's episodes and writes <name>_seeds.md beside it: every seed's success, their mean, standard
# deviation and range.
description: "Seed spread: wo_la and motion_cot under seeds 0, 1, 2"
base: []
grid:
  ablation: [wo_la, motion_cot]
  seed: [0, 1, 2]
rows: [ablation]
