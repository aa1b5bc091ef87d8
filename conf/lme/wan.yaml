# Training the Wan 2.1 VAE latent baseline (paper Table 6, diffusers.AutoencoderKLWan), stage lme;
# its sizes and loss: model.wan and model.vae_loss, conf/model/lme/<preset>.yaml. Clips need 1+4k frames.
kind: wan
clip_len: 17
clip_stride: 1
generic_steps: 0
disc_lr: 2.0e-4
holdout_clips: 16
optim: {steps: 400, batch_size: 8, lr: 5.0e-4, weight_decay: 0.0, warmup_steps: 20, grad_clip: 1.0, ckpt_every: 100, log_every: 10}
