# CLAP's actor as the paper trains it (appendix table: lr 0.0024, batch 192, 5 epochs; LAMB, 2000 warm-up
# steps and cosine to lr/100 as RVT-2). Encoders: SigLIP base patch16-224 (RGB views and the step
# instruction) and DINOv2 base (depth views), frozen here (our choice: the paper does not say; lr 0.0024 is
# RVT-2's from-scratch rate). 224 px views, a 14x14 token grid (SigLIP's own; DINOv2 sees 196 px), RVT-2's
# transformer (64 + 64 channels, width 512, 8 heads, 4 + 4 layers). A smaller batch should scale the lr
# linearly: `--batch-size B` without `--lr` does so.
encoders: pretrained
siglip: google/siglip-base-patch16-224
dinov2: facebook/dinov2-base
freeze_siglip: true
freeze_dinov2: true
view_size: 224
patch_size: 16
zoom: 4.0
text_length: 64
channels: 64
width: 512
heads: 8
within_layers: 4
joint_layers: 4
centre_noise: 0.05
augment: true
optim:
  optimizer: lamb
  lr: 2.4e-3
  batch_size: 192
  epochs: 5
  steps: null
  warmup_steps: 2000
  min_lr_ratio: 0.01
  val_every: 1000
  save_every: 1000
  log_every: 10
