# The RVT-2 baseline as RVT-2 trains it: 224 px views, patch 14 (16x16 tokens a view), 64 + 64 channels,
# width 512, 8 heads, 4 + 4 layers; the text features of CLIP (openai/clip-vit-base-patch32's text model:
# the same 512-wide, 12-layer, 77-token transformer as the CLIP RN50 text encoder RVT-2 uses), frozen;
# LAMB at lr 0.0024 for batch 192 (scale linearly: `--batch-size B` without `--lr` does), 2000 warm-up
# steps, cosine to lr/100; the paper's 5 epochs.
encoders: scratch
baseline: rvt2
clip: openai/clip-vit-base-patch32
freeze_clip: true
view_size: 224
patch_size: 14
zoom: 4.0
text_length: 77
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
