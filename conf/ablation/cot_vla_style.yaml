# @package _global_
# Paper Table 3, "CoT-VLA style" (0.924): world model pre-trained to predict the initial and
# goal frames; the goal is the clip's last frame (f-1 = 15 steps on), the same vf as motion_cot,
# so the two rows differ only by the latent-motion query.
ablation: cot_vla_style
pretrain:
  layout: multiframe
  target: none
  n_frames: 2
  frame_gap: 15
finetune:
  use_query: false
  lambda1: 0.0
  lambda2: 0.0
figures: {family: world model, future_frames: true}
