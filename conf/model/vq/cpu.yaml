# The visual tokenizer (cowvla/models/vq, VQConfig) of the cpu preset: 64 px -> an 8x8 grid of
# 512 codes. Narrow full-resolution levels, where a CPU spends most of the tokenizer's time.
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
