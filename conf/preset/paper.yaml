# @package _global_
# The paper's numbers (Implementation Details): 224x224 16-frame clips for the extractor
# (z_s 4x16x7x7, z_m^h = z_m^w = 8x16x7, D_m = 1792), 256x256 frames for the VQ tokenizer,
# pre-training batch 256 for 10k steps, co-fine-tuning batch 128 for 8k steps, N=2, l_a=10,
# lambda1=0.1, lambda2=0.01 (LIBERO); the model sizes: conf/model/<family>/paper.yaml. Needs
# GPUs; `cowvla bench paper` prints its sizes. The 8.5B decoder with AdamW is 136 GB unsharded:
# train it under torchrun with perf.shard=fsdp2 (a command-line override: config.yaml sets perf
# after the preset).
defaults:
  - /model/vq: paper
  - /model/lme: paper
  - /model/lam: default
  - /model/vla: paper
  - _self_
preset: paper
benchmark:
  image_size: 224
pretrain:
  clip_len: 16
  optim: {steps: 10000, batch_size: 256, lr: 1.0e-4, warmup_steps: 500, ckpt_every: 1000}
finetune:
  n_keyframes: 2
  chunk_len: 10
  lambda1: 0.1
  lambda2: 0.01
  curve_every: 0  # closed-loop points cost GPU time at this size; set a multiple of ckpt_every to get them
  optim: {steps: 8000, batch_size: 128, lr: 5.0e-5, warmup_steps: 300, ckpt_every: 1000}
