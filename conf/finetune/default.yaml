# Co-fine-tuning, paper §3.4: [T, v1, Q, A1, v2, A2, ...]; LIBERO defaults N=2, l_a=10,
# lambda1=0.1, lambda2=0.01 (Implementation Details).
n_keyframes: 2
chunk_len: 10
window_stride: 5      # steps between training-window starts
demos_per_task: null  # co-fine-tune on the first k demos of each task (the data-efficiency sweep); null: all
lambda1: 0.1
lambda2: 0.01
# Not in the paper: an MLP on the hidden state at each boa regresses the chunk's continuous
# actions (L1, this weight) beside the FAST cross-entropy; actions are still decoded as tokens.
chunk_regression_weight: 0.0
# Not in the paper: the observed images the visual stem reads are translated by up to this many
# pixels (a random offset per training window, drawn afresh on every pass; the VQ ids are unchanged). 0: off.
image_shift: 0
use_query: true
init_from_pretrain: true
# Learning curve: closed-loop success on the first curve_episodes_per_task evaluation states
# of every task every curve_every steps (a multiple of optim.ckpt_every; 0 turns it off),
# written to the artifact's learning_curve.csv and logged as curve/*.
curve_every: 300
curve_episodes_per_task: 3
optim:
  steps: 1500
  batch_size: 32
  lr: 1.0e-3
  weight_decay: 0.01
  warmup_steps: 50
  grad_clip: 1.0
  ckpt_every: 100
  log_every: 10
