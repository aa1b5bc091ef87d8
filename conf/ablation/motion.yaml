# @package _global_
# Paper Table 3, "Ours: motion" (0.936): pre-train [T, v1, Q] regressing z_m (no vf);
# co-fine-tune with lambda1 = 0.1, lambda2 = 0.
ablation: motion
pretrain:
  target: motion
  use_vf: false
finetune:
  lambda1: 0.1
  lambda2: 0.0
figures: {family: ours}
