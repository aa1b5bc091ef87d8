# @package _global_
# Paper Table 3, "Ours: motion & cot" (0.947), the main job: pre-train [T, v1, Q, vf]
# regressing z_m plus CE on v1 and vf; co-fine-tune with lambda1 = 0.1, lambda2 = 0.
ablation: motion_cot
pretrain:
  target: motion
  use_vf: true
finetune:
  lambda1: 0.1
  lambda2: 0.0
figures: {family: ours, future_frames: true}
