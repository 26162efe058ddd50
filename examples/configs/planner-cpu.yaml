# The tiny planner (Qwen2.5-VL's architecture at toy size, random weights, every weight trained) on 2 CPU
# cores in about an hour; the numbers behind the step count are in bench/results/planner.txt.
model: tiny
image_size: 224
optim:
  lr: 1.0e-3
  batch_size: 8
  steps: 2000
  epochs: null
  warmup_steps: 100
  val_every: 500
  log_every: 10
  save_every: 500
