# CLAP's actor at toy size on one CPU core for about an hour (the default preset of `clap train-actor`):
# tiny random SigLIP and DINOv2 (the paper's classes; no weights can be downloaded here), every weight
# trained, 112 px views (RVT-2: 224) with a 7x7 token grid, a 2 + 2 layer multi-view transformer.
# Measured (bench/results/actor.txt): about 15 samples/s training on one core with 128 px cameras, so
# 3000 steps of 16 take about an hour. The lr is the paper's 0.0024 at batch 192, scaled linearly to 16.
encoders: pretrained
siglip: tiny
dinov2: tiny
freeze_siglip: false
freeze_dinov2: false
view_size: 112
patch_size: 16
zoom: 4.0
text_length: 64
channels: 32
width: 128
heads: 4
within_layers: 2
joint_layers: 2
centre_noise: 0.05
augment: true
optim:
  optimizer: lamb
  lr: 2.0e-4
  batch_size: 16
  steps: 3000
  epochs: null
  warmup_steps: 150
  min_lr_ratio: 0.01
  val_every: 500
  save_every: 500
  log_every: 10
