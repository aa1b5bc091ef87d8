# @package _global_
# Paper Table 3, "motion latent" (0.877): the query regresses the motion latent z_m in
# pre-training (no vf); fine-tuning, as for the other latent-action rows, reads actions only: no
# query, no latent or visual term.
ablation: motion_latent
pretrain:
  target: motion
  use_vf: false
finetune:
  use_query: false   # nothing would supervise a query in fine-tuning (docs/results.md says what one costs)
  lambda1: 0.0
  lambda2: 0.0
# Fig. 6: a compact latent of the clip without our co-fine-tuning terms sits with the latent actions.
figures: {family: latent action}
