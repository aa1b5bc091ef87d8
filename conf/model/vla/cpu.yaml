# The VLA decoder (cowvla/models/vla, VLAConfig) of the cpu preset: a 4-layer, width-128 Llama,
# trainable on a laptop CPU.
backbone:
  arch: llama
  hidden_size: 128
  num_layers: 4
  num_heads: 4
  num_kv_heads: 4
  intermediate_size: 256
  max_position_embeddings: 1024
  rope_theta: 10000.0
  rms_norm_eps: 1.0e-06
  initializer_range: 0.02
  attention_dropout: 0.0
  tie_word_embeddings: false
  pretrained: null
  dtype: float32
  pretrained_text_rows: true
latent_head_hidden: 256
latent_head_depth: 2
query_init_std: 0.02
cell_embedding: true                  # not in the paper: a learned embedding of its grid cell on every visual token
image_size: ${benchmark.image_size}   # the frames the visual stem reads
# Not in the paper: a convolutional stem adds a continuous feature of its cell to every visual
# token of an observed frame (cowvla/models/vla/visual_features.py).
visual_features: conv
visual_feature_width: 16              # channels of the stem's first convolution
