# @package model
# The latent motion extractors and their loss (cowvla/models/lme: LMEConfig, WanConfig,
# VAELossConfig) of the cpu preset; the lme stage's training lives in conf/lme/<kind>.yaml.

# 64 / (4 * 2) = 8 -> z_s 4x1x8x8, z_m^h/w 8x16x4, D_m = 1024. Departs from the paper in four
# ways, marked below; docs/results.md ("The latent motion extractor") has the runs that chose them.
vidtwin:
  image_size: ${benchmark.image_size}
  num_frames: ${lme.clip_len}
  in_channels: 3
  patch_size: 4
  channels: [32, 64]
  num_res_blocks: 1
  temporal_kernel: 3
  norm_groups: 8
  latent_channels: 128
  num_queries: 1              # paper 16: with more, the structure latent carries the arm's motion itself
  qformer_dim: 64
  qformer_layers: 2
  qformer_heads: 4
  qformer_ffn_dim: 256
  qformer_cross_every: 1
  structure_channels: 64
  structure_down_blocks: 0
  structure_latent_channels: 4
  motion_down_blocks: 1
  motion_latent_channels: 8
  motion_fusion: sum
  still_structure_prob: 1.0   # z_s of every training clip from its first frame held still, so the decoder draws the motion from z_m (VidTwin: 0)
  sample_posterior: false     # decode posterior means (VidTwin decodes a sample)
  logvar_min: -30.0
  logvar_max: 20.0

# Wan's 4 levels at width 8: 64 px -> 8x8 latent, 17 frames -> 5 latent frames, D = 4*5*8*8 = 1280.
wan:
  image_size: ${benchmark.image_size}
  num_frames: ${lme.clip_len}
  base_dim: 8
  z_dim: 4
  dim_mult: [1, 2, 4, 4]
  num_res_blocks: 1
  temporal_downsample: [false, true, true]
  sample_posterior: true

# Both extractors' loss. No perceptual term (it needs local VGG16/LPIPS weights) and no PatchGAN,
# for their CPU cost; in their place the L1 term weights the pixels that change over the clip.
vae_loss:
  rec_loss: l1
  perceptual_weight: 0.0
  lpips_vgg_path: null
  lpips_lin_path: null
  gan_weight: 0.0
  disc_start: 0
  disc_layers: 3
  disc_channels: 64
  adaptive_weight_max: 10000.0
  adaptive_weight_eps: 0.0001
  kl_weight: 1.0e-06
  motion_weight: 4.0          # not in the paper: without it the decoder blurs the small moving arm away
