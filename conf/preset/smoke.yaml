# @package _global_
# Tests: the same pipeline in seconds (32x32 pixels, tiny models, a few steps, few episodes).
# Differs from the paper in every size and step count, not in structure: f=16, N=2, l_a=10.
# The model sizes: conf/model/<family>/smoke.yaml.
defaults:
  - /model/vq: smoke
  - /model/lme: smoke
  - /model/lam: default
  - /model/vla: smoke
  - _self_
preset: smoke
benchmark:
  image_size: 32
  video_episodes_per_task: 1
  play_episodes_per_task: 1
  demos_per_task: 1
  generic_videos: 4
  generic_frames: 20
tokenizer:
  vq: {optim: {steps: 5, batch_size: 8, warmup_steps: 1, ckpt_every: 2, log_every: 1}, holdout_frames: 16, max_train_frames: 256}
  fast: {vocab_size: 300}
  text: {vocab_size: 128}
lme: {optim: {steps: 3, batch_size: 2, warmup_steps: 1, ckpt_every: 2, log_every: 1}, holdout_clips: 2, probe_clips: 16}
lam: {optim: {steps: 3, batch_size: 4, warmup_steps: 1, ckpt_every: 2, log_every: 1}}
pretrain:
  optim: {steps: 4, batch_size: 4, warmup_steps: 1, ckpt_every: 2, log_every: 1}
finetune:
  chunk_regression_weight: 1.0   # as in cpu
  image_shift: 2
  curve_every: 2
  curve_episodes_per_task: 1
  optim: {steps: 4, batch_size: 4, warmup_steps: 1, ckpt_every: 2, log_every: 1}
eval: {episodes_per_task: 1, batch_size: 40, n_videos: 1}
reference:
  state_bc: {hidden: 32, depth: 2, text_dim: 16, entity_dim: 16, entity_layers: 1, optim: {steps: 4, batch_size: 16, warmup_steps: 1, ckpt_every: 2, log_every: 1}}
  pixel_bc: {width: 8, keypoints: 4, groups: 2, hidden: 32, text_dim: 16, optim: {steps: 4, batch_size: 8, warmup_steps: 1, ckpt_every: 2, log_every: 1}}
