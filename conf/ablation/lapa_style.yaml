# @package _global_
# Paper Table 3, "LAPA style" (0.716): pre-train to predict LAPA latent-action ids of a frame
# pair ~0.6 s apart (4 tokens, codebook 8); fine-tune on actions only.
ablation: lapa_style
defaults:
  - override /lam: lapa
pretrain:
  layout: latent_action
  target: none
  use_vf: false
finetune:
  use_query: false
  lambda1: 0.0
  lambda2: 0.0
figures: {family: latent action}
