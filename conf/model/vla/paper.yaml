# The VLA decoder (cowvla/models/vla, VLAConfig) of the paper preset: Emu3-8.5B-shaped (UniVLA's
# design on Emu3): width 4096, 32 layers, 32 heads with 8 key/value heads, SwiGLU width 14336,
# rotary base 1e6, 9216 positions; it reads VQ ids only (no cell embedding, no visual stem).
backbone:
  arch: llama
  hidden_size: 4096
  num_layers: 32
  num_heads: 32
  num_kv_heads: 8
  intermediate_size: 14336
  max_position_embeddings: 9216
  rope_theta: 1000000.0
  rms_norm_eps: 1.0e-05
  initializer_range: 0.02
  attention_dropout: 0.0
  tie_word_embeddings: false
  pretrained: null
  dtype: float32
  pretrained_text_rows: true
latent_head_hidden: 4096
latent_head_depth: 2
query_init_std: 0.02
cell_embedding: false
image_size: ${benchmark.image_size}
visual_features: none
