# @package _global_
# Meta-World's MT10 (metaworld 3.1.1's own list and order) as suite `mt10`; everything else as in
# metaworld_mt50.yaml, whose difficulty groups stay available as further suites (eval.suites=[easy]).
# The other 40 tasks appear only in the action-free video (play_episodes_per_task each).
defaults:
  - metaworld_mt50
  - _self_
benchmark:
  name: metaworld_mt10
  suites: [mt10]
  tasks:
    mt10: [reach-v3, push-v3, pick-place-v3, door-open-v3, drawer-open-v3, drawer-close-v3,
           button-press-topdown-v3, peg-insert-side-v3, window-open-v3, window-close-v3]
  task_indices: {mt10: null}
