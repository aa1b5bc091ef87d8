# @package _global_
# Paper Table 3, "structure latent" (0.817): the query regresses the extractor's structure
# latent z_s in pre-training (no vf); fine-tuning, as for the other latent-action rows, reads
# actions only: no query, no latent or visual term.
ablation: structure_latent
pretrain:
  target: structure
  use_vf: false
finetune:
  use_query: false   # nothing would supervise a query in fine-tuning (docs/results.md says what one costs)
  lambda1: 0.0
  lambda2: 0.0
# Fig. 6: a compact latent of the clip without our co-fine-tuning terms sits with the latent actions.
figures: {family: latent action}
