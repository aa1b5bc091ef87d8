# @package model
# The latent motion extractors and their loss (cowvla/models/lme) of the paper preset.

# 224 / (4 * 2^2) = 14 = VidTwin's 14x14 patch grid; one stride-2 block per branch -> 7x7:
# z_s 4x16x7x7, z_m^h = z_m^w = 8x16x7, D_m = 1792. d_s = 4 as the paper states (the released
# VidTwin config has expect_ch = 8).
vidtwin:
  image_size: 224
  num_frames: ${lme.clip_len}
  in_channels: 3
  patch_size: 4
  channels: [128, 256, 512]
  num_res_blocks: 2
  temporal_kernel: 3
  norm_groups: 32
  latent_channels: 768
  num_queries: 16
  qformer_dim: 64
  qformer_layers: 6
  qformer_heads: 8
  qformer_ffn_dim: 768
  qformer_cross_every: 2
  structure_channels: 128
  structure_down_blocks: 1
  structure_latent_channels: 4
  motion_down_blocks: 1
  motion_latent_channels: 8
  motion_fusion: sum
  still_structure_prob: 0.0
  sample_posterior: true
  logvar_min: -30.0
  logvar_max: 20.0

# The released Wan 2.1 VAE architecture (diffusers defaults), at the paper's 224 px.
wan:
  image_size: 224
  num_frames: ${lme.clip_len}
  base_dim: 96
  z_dim: 16
  dim_mult: [1, 2, 4, 4]
  num_res_blocks: 2
  temporal_downsample: [false, true, true]
  sample_posterior: true

# VidTwin's released loss weights, with the paper's KL weight; perceptual_weight > 0 needs the
# two LPIPS paths (there is no download).
vae_loss:
  rec_loss: l1
  perceptual_weight: 0.05
  lpips_vgg_path: null
  lpips_lin_path: null
  gan_weight: 0.05
  disc_start: 20001
  disc_layers: 3
  disc_channels: 64
  adaptive_weight_max: 10000.0
  adaptive_weight_eps: 0.0001
  kl_weight: 1.0e-06
  motion_weight: 0.0
