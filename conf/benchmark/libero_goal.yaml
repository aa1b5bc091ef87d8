# @package _global_
# LIBERO's libero_goal suite alone (see libero_mixed.yaml).
defaults:
  - libero_mixed
  - _self_
benchmark:
  name: libero_goal
  suites: [goal]
