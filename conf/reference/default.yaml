# Reference policies of the learnability ladder (stages state_bc and pixel_bc): behaviour
# cloning of l_a-step action chunks (l_a = finetune.chunk_len) on the demos, L1 loss. Not in
# the paper; the yardsticks the decoder is measured against (cowvla/models/reference).
rows: [state_bc, pixel_bc]   # reference policies `cowvla train` prints beside its own (built if missing); [] for none
state_bc:
  encoder: entities   # a transformer over one token per entity slot (mlp: the flat vector into the MLP head)
  hidden: 512
  depth: 3
  text_dim: 64
  entity_dim: 128
  entity_layers: 2
  entity_heads: 4
  optim: {steps: 8000, batch_size: 256, lr: 1.0e-3, weight_decay: 1.0e-4, warmup_steps: 100, grad_clip: 1.0, ckpt_every: 1000, log_every: 50}
pixel_bc:
  width: 32
  keypoints: 32
  groups: 8
  shift: 2
  hidden: 512
  text_dim: 64
  # 6,000 x 64 frames, chosen on the validation seeds (docs/results.md, "`pixel_bc` at 384,000 samples").
  optim: {steps: 6000, batch_size: 64, lr: 1.0e-3, weight_decay: 1.0e-4, warmup_steps: 100, grad_clip: 1.0, ckpt_every: 500, log_every: 50}
