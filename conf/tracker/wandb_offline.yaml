# W&B offline: no key, no network; `wandb sync outputs/runs/<run>/wandb/offline-run-*` uploads later.
kind: wandb
mode: offline
project: cowvla
entity: null
