# @package _global_
# LIBERO (cowvla/benchmarks/libero.py): the four evaluation suites co-fine-tuned together, as the
# paper does. Training data: a dataset made by `cowvla data import libero` (data.source=DIR);
# evaluation: the real simulator (pip install -e .[libero]; make libero-deps).
benchmark:
  kind: libero
  name: libero_mixed
  image_size: 64             # LIBERO's files hold 128x128 frames, resized to this (the CPU default; the paper preset: 224)
  fps: 20                    # LIBERO's control frequency
  suites: [spatial, object, goal, long]   # libero_spatial, libero_object, libero_goal, libero_10
  demos_per_task: 50         # LIBERO ships 50 demos per task; fewer takes the first k of each
  task_indices: {spatial: null, object: null, goal: null, long: null}   # suite -> the indices of its tasks to evaluate; null: all ten
  seed: 0
  generic_videos: 64         # non-robot moving shapes for the extractor's adaptation study
  generic_frames: 32
  views: [agentview, wrist]  # every keyframe holds the VQ tokens of both views, third-person first
  settle_steps: 10           # no-op steps after a reset while objects settle, before the policy acts
  max_steps: {spatial: 220, object: 280, goal: 300, long: 520}   # the published evaluations' limits
eval:                      # LIBERO's protocol: the suites above, one episode per official initial state
  suites: ${benchmark.suites}
  episodes_per_task: 50
  batch_size: 10             # environments stepped in one loop (the simulator runs them one after another)
