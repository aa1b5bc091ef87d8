# @package _global_
# Tests: the same pipeline in seconds (32x32 pixels, tiny models, a few steps, few episodes).
# Differs from the paper in every size and step count, not in structure: f=16, N=2, l_a=10.
preset: smoke
benchmark:
  image_size: 32
  suites: [spatial, object, goal, long]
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
# --- model sizes: the one place they live; each family's config dataclass checks them ---
model:
  vq:
    image_size: ${benchmark.image_size}
    block_out_channels: [16, 16, 32, 32]
    layers_per_block: 1
    latent_channels: 8
    vq_embed_dim: 8
    codebook_size: 64
    norm_num_groups: 8
    mid_block_add_attention: false
    norm_type: group
    reconstruction_loss: l1
    reconstruction_weight: 1.0
    codebook_weight: 1.0
    commitment_weight: 0.25
    codebook_init: data
    dead_code_threshold_ratio: 0.1
    usage_decay: 0.9
  # 32 / (4 * 2) = 4. Keeps two queries and posterior sampling so the smoke chain runs the
  # paper's code paths.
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
  # Exercises every term that needs no downloaded weights.
  vae_loss: {rec_loss: l1, perceptual_weight: 0.0, lpips_vgg_path: null, lpips_lin_path: null, gan_weight: 0.05,
    disc_start: 0, disc_layers: 2, disc_channels: 8, adaptive_weight_max: 10000.0, adaptive_weight_eps: 0.0001,
    kl_weight: 1.0e-06, motion_weight: 0.0}
  lapa: {image_size: '${benchmark.image_size}', patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4, encoder_depth: 2,
    decoder_depth: 2, n_tokens: 4, codebook_size: 8, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25, dead_code_threshold_ratio: 0.1,
    frame_gap: 0.6}
  villa_x: {image_size: '${benchmark.image_size}', patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4,
    encoder_depth: 2, decoder_depth: 2, n_tokens: 4, codebook_size: 32, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25,
    dead_code_threshold_ratio: 0.1, max_frames: 8}
  # The smallest decoder that still exercises every code path.
  vla:
    backbone: {arch: llama, hidden_size: 32, num_layers: 2, num_heads: 2, num_kv_heads: 1, intermediate_size: 64,
      max_position_embeddings: 512, rope_theta: 10000.0, rms_norm_eps: 1.0e-06, initializer_range: 0.02, attention_dropout: 0.0,
      tie_word_embeddings: false, pretrained: null, dtype: float32, pretrained_text_rows: true}
    latent_head_hidden: 32
    latent_head_depth: 2
    query_init_std: 0.02
    cell_embedding: true
    image_size: ${benchmark.image_size}   # the frames the visual stem reads
    visual_features: conv
    visual_feature_width: 8
    visual_keypoints: 4
    visual_film: false
