# VLA pre-training, paper §3.3: [T, v1, Q, vf], loss ||z_hat - z_m||^2 + CE(v1) + CE(vf).
enabled: true
layout: latent        # cowvla.stages.pretrain.LAYOUTS
target: motion        # cowvla.stages.latents.TARGETS, or none
use_v1: true
use_vf: true
latent_weight: 1.0
clip_len: 16          # f = 16 (paper)
window_stride: 4      # steps between consecutive clip starts
n_frames: 2
frame_gap: 10
optim:
  steps: 300
  batch_size: 32
  lr: 1.0e-3
  weight_decay: 0.01
  warmup_steps: 50
  grad_clip: 1.0
  ckpt_every: 100
  log_every: 10
