# @package _global_
# Default laptop size: the paper's structure and values (f=16, N=2, l_a=10, lambdas) at
# 64x64 pixels with tiny models; the main job's chain took 75 minutes on two idle cores from a fresh clone.
defaults:
  - override /benchmark: tabletop_cpu
preset: cpu
eval:
  episodes_per_task: 40   # 800 episodes over tabletop_cpu's 20 tasks
finetune:
  # Not in the paper: each chunk's continuous actions are also regressed (L1) from the hidden
  # state at its boa, beside the FAST cross-entropy; actions are still decoded as FAST tokens.
  # Chosen on the validation seeds (docs/results.md): at 128,000 samples it doubled wo_la's success.
  chunk_regression_weight: 1.0
  # Not in the paper: ±2-pixel random shifts of the frames the visual stem reads, as pixel_bc
  # trains with, drawn afresh on every pass over the windows; chosen on the validation seeds
  # (docs/results.md).
  image_shift: 2
  # Every window start (the default takes every 5th), and 10,000 steps of 16 = 160,000 samples:
  # smaller batches teach more per sample. On the validation seeds the main job scores 0.27 with
  # 4,000 x 32, 0.43 with 8,000 x 16, 0.51 with 16,000 x 8 (128,000 samples each), 0.53 with
  # 8,000 x 32 and 0.59 with 10,000 x 16 (docs/results.md). The paper: 8,000 x 128.
  window_stride: 1
  curve_every: 1000
  optim: {steps: 10000, batch_size: 16}
# --- model sizes: the one place they live; each family's config dataclass checks them ---
model:
  # Narrow full-resolution levels: they dominate CPU time.
  vq:
    image_size: ${benchmark.image_size}
    block_out_channels: [16, 32, 64, 64]
    layers_per_block: 1
    latent_channels: 16
    vq_embed_dim: 16
    codebook_size: 512
    norm_num_groups: 8
    mid_block_add_attention: true
    norm_type: group
    reconstruction_loss: l1
    reconstruction_weight: 1.0
    codebook_weight: 1.0
    commitment_weight: 0.25
    codebook_init: data
    dead_code_threshold_ratio: 0.1
    usage_decay: 0.9
  # 64 / (4 * 2) = 8 -> z_s 4x1x8x8, z_m^h/w 8x16x4, D_m = 1024. Two departures from the paper,
  # without which a few CPU minutes of training give a motion latent whose swap moves nothing
  # in the arm region (docs/results.md): one query (paper 16; with more, the structure latent
  # carries the arm's motion itself) and posterior means decoded (VidTwin samples; at KL weight
  # 1e-6 the log-variance stays near 0, so a sample is unit noise over close motion means).
  vidtwin:
    image_size: ${benchmark.image_size}
    num_frames: ${lme.clip_len}
    in_channels: 3
    patch_size: 4
    # Half the width of the first cpu extractor trains twice as many clips a second and measured
    # the same arm share and z_m probe; its main job matched the wide one's on the validation
    # seeds (docs/results.md).
    channels: [32, 64]
    num_res_blocks: 1
    temporal_kernel: 3
    norm_groups: 8
    latent_channels: 128
    num_queries: 1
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
    # z_s of every training clip is taken from its first frame held still (VidTwin: from the clip),
    # so the decoder must draw the motion from z_m; with the motion-weighted loss below this made
    # z_m carry the arm's displacement (probe R² 0.83 against 0.54) at 400 steps (docs/results.md).
    motion_fusion: sum
    still_structure_prob: 1.0
    sample_posterior: false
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
  # No perceptual term (it needs local VGG16/LPIPS weights) and no PatchGAN: a 64-wide one makes a
  # CPU step ~4x dearer, and a 16-wide one from mid-stage changed no measure in 1,000 steps. In
  # their place the L1 term of the LME and of the Wan baseline weights the pixels that change over
  # the clip (motion_weight, not in the paper); without it the LME's decoder blurs the small moving
  # arm away (docs/results.md).
  vae_loss: {rec_loss: l1, perceptual_weight: 0.0, lpips_vgg_path: null, lpips_lin_path: null, gan_weight: 0.0,
    disc_start: 0, disc_layers: 3, disc_channels: 64, adaptive_weight_max: 10000.0, adaptive_weight_eps: 0.0001,
    kl_weight: 1.0e-06, motion_weight: 4.0}
  lapa: {image_size: '${benchmark.image_size}', patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4, encoder_depth: 2,
    decoder_depth: 2, n_tokens: 4, codebook_size: 8, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25, dead_code_threshold_ratio: 0.1,
    frame_gap: 0.6}
  villa_x: {image_size: '${benchmark.image_size}', patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4,
    encoder_depth: 2, decoder_depth: 2, n_tokens: 4, codebook_size: 32, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25,
    dead_code_threshold_ratio: 0.1, max_frames: 8}
  # 4 layers, width 128: trainable on a laptop CPU.
  vla:
    backbone: {arch: llama, hidden_size: 128, num_layers: 4, num_heads: 4, num_kv_heads: 4, intermediate_size: 256,
      max_position_embeddings: 1024, rope_theta: 10000.0, rms_norm_eps: 1.0e-06, initializer_range: 0.02, attention_dropout: 0.0,
      tie_word_embeddings: false, pretrained: null, dtype: float32, pretrained_text_rows: true}
    latent_head_hidden: 256
    latent_head_depth: 2
    query_init_std: 0.02
    cell_embedding: true
    image_size: ${benchmark.image_size}   # the frames the visual stem reads
    # Not in the paper: a convolutional stem adds a continuous feature of its cell to every
    # visual token of an observed frame (models/vla/visual_features.py). The paper preset reads ids only.
    visual_features: conv
    visual_feature_width: 16   # 1.5x cheaper a step than 32; the width of every 128,000-sample run (docs/results.md)
    visual_keypoints: 32     # with visual_features=keypoints
    visual_film: false       # the instruction FiLMs the stem (models/vla/visual_features.py)
