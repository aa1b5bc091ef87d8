# @package _global_
# The paper's numbers (Implementation Details): 224x224 16-frame clips for the extractor
# (z_s 4x16x7x7, z_m^h = z_m^w = 8x16x7, D_m = 1792), 256x256 frames for the VQ tokenizer,
# pre-training batch 256 for 10k steps, co-fine-tuning batch 128 for 8k steps, N=2, l_a=10,
# lambda1=0.1, lambda2=0.01 (LIBERO). Needs GPUs; `cowvla bench paper` prints its sizes. The 8.5B
# decoder with AdamW is 136 GB unsharded: train it under torchrun with perf.shard=fsdp2 (a command-line
# override: config.yaml sets perf after the preset).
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
# --- model sizes: the one place they live; each family's config dataclass checks them ---
model:
  # The Emu3 vision tokenizer CoWVLA inherits through UniVLA: 8x spatial compression, 32,768
  # 4-dimensional codes, MoVQ-style spatially conditioned decoder norm (frames one at a time).
  vq:
    image_size: 256
    block_out_channels: [128, 256, 256, 512]
    layers_per_block: 2
    latent_channels: 4
    vq_embed_dim: 4
    codebook_size: 32768
    norm_num_groups: 32
    mid_block_add_attention: true
    norm_type: spatial
    reconstruction_loss: l1
    reconstruction_weight: 1.0
    codebook_weight: 1.0
    commitment_weight: 0.25
    codebook_init: data
    dead_code_threshold_ratio: 0.1
    usage_decay: 0.9
  # 224 / (4 * 2^2) = 14 = VidTwin's 14x14 patch grid; one stride-2 block per branch -> 7x7.
  # d_s = 4 as the paper states (the released VidTwin config has expect_ch = 8).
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
  # VidTwin's released loss weights, with the paper's KL weight; perceptual_weight > 0 needs LPIPS paths.
  vae_loss: {rec_loss: l1, perceptual_weight: 0.05, lpips_vgg_path: null, lpips_lin_path: null, gan_weight: 0.05,
    disc_start: 20001, disc_layers: 3, disc_channels: 64, adaptive_weight_max: 10000.0, adaptive_weight_eps: 0.0001,
    kl_weight: 1.0e-06, motion_weight: 0.0}
  lapa: {image_size: 224, patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4, encoder_depth: 2, decoder_depth: 2,
    n_tokens: 4, codebook_size: 8, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25, dead_code_threshold_ratio: 0.1,
    frame_gap: 0.6}
  villa_x: {image_size: 224, patch_size: 8, channels: 3, width: 64, heads: 4, mlp_ratio: 4, encoder_depth: 2, decoder_depth: 2,
    n_tokens: 4, codebook_size: 32, code_dim: 16, vq_decay: 0.8, commitment_weight: 0.25, dead_code_threshold_ratio: 0.1,
    max_frames: 8}
  # Emu3-8.5B-shaped Llama decoder (UniVLA design on Emu3): width 4096, 32 layers, 32 heads with
  # 8 key/value heads, SwiGLU width 14336, rotary base 1e6, 9216 positions; D_m = 1792.
  vla:
    backbone: {arch: llama, hidden_size: 4096, num_layers: 32, num_heads: 32, num_kv_heads: 8, intermediate_size: 14336,
      max_position_embeddings: 9216, rope_theta: 1000000.0, rms_norm_eps: 1.0e-05, initializer_range: 0.02, attention_dropout: 0.0,
      tie_word_embeddings: false, pretrained: null, dtype: float32, pretrained_text_rows: true}
    latent_head_hidden: 4096
    latent_head_depth: 2
    query_init_std: 0.02
    cell_embedding: false
    image_size: ${benchmark.image_size}   # the frames the visual stem reads
    visual_features: none
