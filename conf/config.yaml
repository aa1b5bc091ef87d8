# Primary config of `cowvla train` / `cowvla eval`. Groups mirror the code:
#   benchmark -> cowvla/envs + cowvla/data, tokenizer -> cowvla/tokenizers + cowvla/models/vq,
#   lme -> cowvla/models/lme, lam -> cowvla/models/lam, pretrain/finetune -> cowvla/models/vla,
#   eval -> cowvla/evaluation, tracker -> cowvla/tracking, analysis -> analysis/ (cowvla analyze),
#   preset -> model sizes (smoke/cpu/paper: its defaults pick conf/model/<family>/<preset>.yaml)
#   and training budgets.
defaults:
  - cowvla_schema
  - tokenizer: default
  - lme: vidtwin
  - lam: none
  - pretrain: default
  - finetune: default
  - eval: default
  - benchmark: tabletop   # after eval: a benchmark file may set its own evaluation protocol (libero_*)
  - reference: default
  - tracker: wandb_offline
  - paths: default
  - launcher: serial
  - analysis: default
  - preset: cpu
  - ablation: null
  - _self_

experiment: default   # W&B group of a train run (a sweep sets its own name)
seed: 0
device: auto          # auto -> cuda when available (bf16 autocast), else cpu (fp32)
threads: 0
data:
  source: null        # an imported dataset (cowvla data import libero ...) for benchmark=libero_*
stages:
  force: []           # stages to rebuild although their artifact exists, e.g. [finetune] or [latents]
perf:                 # how fast, not what: never part of an artifact key (`cowvla bench train` shows each effect)
  prefetch: false     # collate the next batch on a background thread while this one trains
  attention: sdpa     # the decoder's attention: sdpa (torch's fused kernel) | eager (matmul + softmax)
  compile: false      # torch.compile each decoder layer (inductor; the first steps compile)
  shard: none         # the VLA decoder under torchrun: none (DDP, full weights on every rank) | fsdp2 (fully_shard per layer)
  # bf16 autocast on CPU, as on CUDA: fast where the CPU has bf16 matrix units (AMX); pair it with
  # attention=eager (torch's fused CPU attention is slower in bf16). It rounds as a GPU does and,
  # like the device, is not part of an artifact key: use stages.force to retrain a cached stage.
  cpu_bf16: false
  # On the CPU, stages that do not depend on each other side by side in their own processes,
  # `threads` (else every core) split between them (cowvla.stages.scheduler). Off: on 2 cores VQ and
  # the extractor side by side train 14% slower than one after the other (docs/results.md#speed).
  concurrent_stages: false
  env_workers: 2      # processes that record Meta-World's scripted episodes (the data are the same for any number)
artifacts:
  verify: size        # checks before reusing an artifact: size (manifest + file sizes) | full (+ checksums)
  on_damage: error    # a damaged artifact: error (one line naming the file) | rebuild (warn, rebuild it)
