# @package _global_
# Default laptop size: the paper's structure and values (f=16, N=2, l_a=10, lambdas) at
# 64x64 pixels with tiny models (the model sizes: conf/model/<family>/cpu.yaml).
defaults:
  - /model/vq: cpu
  - /model/lme: cpu
  - /model/lam: default
  - /model/vla: cpu
  - _self_
  - override /benchmark: tabletop_cpu
preset: cpu
finetune:
  # Not in the paper: each chunk's continuous actions are also regressed (L1) from the hidden
  # state at its boa, beside the FAST cross-entropy; actions are still decoded as FAST tokens.
  chunk_regression_weight: 1.0
  # Not in the paper: ±2-pixel random shifts of the frames the visual stem reads, as pixel_bc
  # trains with, drawn afresh on every pass over the windows.
  image_shift: 2
  # Every window start (the default takes every 5th), and 10,000 steps of 16 = 160,000 samples
  # (the paper: 8,000 x 128). All three were chosen on the validation seeds (docs/results.md).
  window_stride: 1
  curve_every: 1000
  optim: {steps: 10000, batch_size: 16}
