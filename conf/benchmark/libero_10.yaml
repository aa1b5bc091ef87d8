# @package _global_
# LIBERO's libero_10 suite alone (LIBERO-Long, our suite `long`; see libero_mixed.yaml).
defaults:
  - libero_mixed
  - _self_
benchmark:
  name: libero_10
  suites: [long]
