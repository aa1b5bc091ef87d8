# @package _global_
# Paper Table 3, "UniVLA style" (0.942): world model pre-trained to predict the VQ tokens of
# 6 frames ~1 s apart (no query, no latent); fine-tuning on actions only.
ablation: univla_style
pretrain:
  layout: multiframe
  target: none
  n_frames: 6
  frame_gap: 10
finetune:
  use_query: false
  lambda1: 0.0
  lambda2: 0.0
figures: {family: world model, future_frames: true}
