# Closed-loop evaluation on the fixed initial states of every suite.
policy: checkpoint    # see `cowvla eval --help` (cowvla.stages.eval.POLICIES)
checkpoint: null      # a finetune artifact dir; null -> the one this run built
remote: null          # ws://HOST:PORT of a `cowvla serve`, for policy=remote
episodes_per_task: 20
batch_size: 100
n_videos: 4
suites: [spatial, object, goal, long]
temperature: 0.0      # 0 -> greedy constrained decoding
initial_states: eval  # eval: the fixed held-out seeds | demos: the demos' own initial states (seen in training)
