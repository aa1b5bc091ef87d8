# @package model
# The latent motion extractors and their loss (cowvla/models/lme) of the smoke preset: the
# smallest sizes that still run the paper's code paths (two queries, posterior sampling, a PatchGAN).

# 32 / (4 * 2) = 4.
vidtwin:
  image_size: ${benchmark.image_size}
  num_frames: ${lme.clip_len}
  in_channels: 3
  patch_size: 4
  channels: [16, 32]
  num_res_blocks: 1
  temporal_kernel: 3
  norm_groups: 4
  latent_channels: 32
  num_queries: 2
  qformer_dim: 16
  qformer_layers: 1
  qformer_heads: 2
  qformer_ffn_dim: 32
  qformer_cross_every: 1
  structure_channels: 16
  structure_down_blocks: 1
  structure_latent_channels: 2
  motion_down_blocks: 1
  motion_latent_channels: 2
  motion_fusion: sum
  still_structure_prob: 0.0
  sample_posterior: true
  logvar_min: -30.0
  logvar_max: 20.0

wan:
  image_size: ${benchmark.image_size}
  num_frames: ${lme.clip_len}
  base_dim: 8
  z_dim: 2
  dim_mult: [1, 2, 2]
  num_res_blocks: 1
  temporal_downsample: [true, true]
  sample_posterior: true

# Every term that needs no downloaded weights.
vae_loss:
  rec_loss: l1
  perceptual_weight: 0.0
  lpips_vgg_path: null
  lpips_lin_path: null
  gan_weight: 0.05
  disc_start: 0
  disc_layers: 2
  disc_channels: 8
  adaptive_weight_max: 10000.0
  adaptive_weight_eps: 0.0001
  kl_weight: 1.0e-06
  motion_weight: 0.0
