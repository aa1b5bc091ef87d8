# @package _global_
# Paper Table 3, "villa-X style" (0.812): pre-train to predict villa-X latent-action ids for
# each transition of a multi-frame clip (4 tokens, codebook 32, causal in time); fine-tune on actions.
ablation: villa_x_style
defaults:
  - override /lam: villa_x
pretrain:
  layout: latent_action
  target: none
  use_vf: false
finetune:
  use_query: false
  lambda1: 0.0
  lambda2: 0.0
figures: {family: latent action}
