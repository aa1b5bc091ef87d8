# @package _global_
# LIBERO's libero_object suite alone (see libero_mixed.yaml).
defaults:
  - libero_mixed
  - _self_
benchmark:
  name: libero_object
  suites: [object]
