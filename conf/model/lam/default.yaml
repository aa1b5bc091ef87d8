# @package model
# The latent-action models of the LAPA / villa-X baselines (cowvla/models/lam: LAPAConfig,
# VillaXConfig), one size for every preset; they read frames at the benchmark's size.

# A frame pair -> 4 tokens from a codebook of 8 (LAPA).
lapa:
  image_size: ${benchmark.image_size}
  patch_size: 8
  channels: 3
  width: 64
  heads: 4
  mlp_ratio: 4
  encoder_depth: 2
  decoder_depth: 2
  n_tokens: 4
  codebook_size: 8
  code_dim: 16
  vq_decay: 0.8
  commitment_weight: 0.25
  dead_code_threshold_ratio: 0.1

# Every transition of a clip -> 4 tokens from a codebook of 32, causal in time (villa-X).
villa_x:
  image_size: ${benchmark.image_size}
  patch_size: 8
  channels: 3
  width: 64
  heads: 4
  mlp_ratio: 4
  encoder_depth: 2
  decoder_depth: 2
  n_tokens: 4
  codebook_size: 32
  code_dim: 16
  vq_decay: 0.8
  commitment_weight: 0.25
  dead_code_threshold_ratio: 0.1
  max_frames: 8
