# The VLA decoder (cowvla/models/vla, VLAConfig) of the smoke preset: the smallest decoder that
# still runs every code path of the cpu one.
backbone:
  arch: llama
  hidden_size: 32
  num_layers: 2
  num_heads: 2
  num_kv_heads: 1
  intermediate_size: 64
  max_position_embeddings: 512
  rope_theta: 10000.0
  rms_norm_eps: 1.0e-06
  initializer_range: 0.02
  attention_dropout: 0.0
  tie_word_embeddings: false
  pretrained: null
  dtype: float32
  pretrained_text_rows: true
latent_head_hidden: 32
latent_head_depth: 2
query_init_std: 0.02
cell_embedding: true
image_size: ${benchmark.image_size}
visual_features: conv
visual_feature_width: 8
