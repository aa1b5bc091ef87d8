# The visual tokenizer (cowvla/models/vq, VQConfig) of the smoke preset: 32 px -> a 4x4 grid of 64 codes.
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
