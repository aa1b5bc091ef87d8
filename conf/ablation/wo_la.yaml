# @package _global_
# Paper Table 3, "w/o LA" (0.448): no pre-training; co-fine-tune from scratch on actions only.
ablation: wo_la
pretrain:
  enabled: false
  target: none
finetune:
  init_from_pretrain: false
  use_query: false
  lambda1: 0.0
  lambda2: 0.0
# No pre-training, hence no throughput to plot: not in Fig. 6.
