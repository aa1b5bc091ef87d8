# The built-in LIBERO-shaped tabletop world (cowvla/envs/tabletop) and its splits.
kind: tabletop
name: tabletop
image_size: 64
fps: 10
suites: [spatial, object, goal, long]
video_episodes_per_task: 20
play_episodes_per_task: 10
demos_per_task: 25         # LIBERO has 50 per task; 25 keeps the VQ encode of the demos to about a minute
generic_videos: 64
generic_frames: 32
perturb_prob: 0.3
task_indices: null         # suite -> the indices of its tasks to use; null: all ten of every suite
clutter: 1.0               # background clutter: 1 the full cluttered table, 0 a plain one
seed: 0
