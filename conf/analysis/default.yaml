# `cowvla analyze WHAT`: each analysis reads the latest matching artifact or run unless told which.
out: null          # output folder; null -> <paths.root>/analysis/<WHAT>
lme: null          # motion-clusters, cross-recon, sm-recon: an lme artifact folder; null -> the latest VidTwin one
n_clips: 200       # motion-clusters: clips of the lme's video split, spread evenly over its episodes
k: 4               # motion-clusters: KMeans clusters (the appendix figure shows 4)
length: 32         # motion-clusters: steps each clip's PCA trajectory is resampled to
n_demos: 16        # cross-recon: demos averaged; sm-recon shows the one whose arm moves most
n_examples: 4      # future-frames: demo episodes, one figure row each
ablations: null    # future-frames [univla_style, cot_vla_style, motion_cot] / efficiency (every ablation) when null
sweep: null        # sensitivity (null -> n_la_grid); tables needs one (analysis.sweep=NAME)
seed: 0            # shuffled-mask baseline, KMeans, which clips the examples show
checkpoint: null   # policy-probes: a finetune artifact folder; null -> the latest one
probe_episodes: 4  # policy-probes: expert episodes per task of every evaluation suite
bench: null        # efficiency: a bench_train.json of `cowvla bench train`; null -> the latest bench run (else training runs)
