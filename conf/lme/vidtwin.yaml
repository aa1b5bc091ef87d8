# Training the VidTwin-style structure/motion video VAE (paper §3.2), stage lme; its sizes and
# loss: model.vidtwin and model.vae_loss, conf/model/lme/<preset>.yaml.
kind: vidtwin
clip_len: 16        # f = 16 (paper)
clip_stride: 1
generic_steps: 0    # > 0: pre-train on generic video first, then adapt on robot video (Table 5)
disc_lr: 2.0e-4     # the PatchGAN discriminator's learning rate (model.vae_loss.gan_weight > 0)
holdout_clips: 16
probe_clips: 512     # demo clips of the z_m / z_s -> end-effector displacement probes; 0: none
optim: {steps: 1000, batch_size: 8, lr: 1.0e-3, weight_decay: 0.0, warmup_steps: 20, grad_clip: 1.0, ckpt_every: 100, log_every: 10}
