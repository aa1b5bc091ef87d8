# @package _global_
# LIBERO's libero_spatial suite alone (see libero_mixed.yaml).
defaults:
  - libero_mixed
  - _self_
benchmark:
  name: libero_spatial
  suites: [spatial]
