# @package _global_
# Paper Table 6, "Wan 2.1 VAE" (0.920): as motion_cot, but the query regresses the flattened
# Wan 2.1 VAE latent z (clips of 1+4k = 17 frames) in pre-training and fine-tuning.
ablation: wan_latent
defaults:
  - override /lme: wan
pretrain:
  target: wan
  use_vf: true
  clip_len: 17
finetune:
  lambda1: 0.1
  lambda2: 0.0
# Fig. 6: our recipe with another extractor.
figures: {family: ours}
