# The visual tokenizer (cowvla/models/vq, VQConfig) of the paper preset: the Emu3 vision tokenizer
# CoWVLA inherits through UniVLA: 8x spatial compression, 32,768 4-dimensional codes, MoVQ-style
# spatially conditioned decoder norm (frames one at a time).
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
