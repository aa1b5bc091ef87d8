# @package _global_
# The built-in world calibrated to CPU budgets (the cpu preset's benchmark): the same four
# LIBERO-shaped suites, five tasks each, 100 demos per task, less background clutter.
defaults:
  - tabletop@benchmark
  - _self_
benchmark:
  task_indices:
    spatial: [0, 3, 4, 7, 8]   # every selector (leftmost, rightmost, front, back, centre), both targets
    object: [0, 1, 4, 7, 8]    # red cube, blue ball, purple triangle, pink ball, white diamond, three distractors each
    goal: [0, 3, 6, 7, 8]      # place on the plate, in the bowl, press, stack, move to a table region
    long: [0, 2, 3, 5, 6]      # two sub-goals: place+place, press+place, basket, place+press, spatial pair
  demos_per_task: 100
  clutter: 0.25
eval:
  episodes_per_task: 40      # 800 episodes over the 20 tasks
