# The RVT-2 baseline at toy size (`clap train-actor --baseline rvt2`): coarse and fine multi-view
# transformers with RVT-2's patchify of the raw channels, a tiny random CLIP text model (trained) on the
# whole task description; the same views, grid, widths and steps as actor-cpu.yaml so that the two see
# the same data. Two stages cost about twice the actor per step (bench/results/actor.txt: 8-9 samples/s
# on one busy core against the actor's 11-13): about 1.5 h on one core, about an hour on two threads.
encoders: scratch
baseline: rvt2
clip: tiny
freeze_clip: false
view_size: 112
patch_size: 16
zoom: 4.0
text_length: 128  # bytes (the tiny tokenizer is byte-level): whole task descriptions run past 100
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
