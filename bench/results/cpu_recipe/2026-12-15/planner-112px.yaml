# The second planner run of the CPU recipe: 112 px views (16 image tokens a view instead of 64: about 3x
# the samples per second) and a quarter of the language-plan passes, so that more of the hour goes to
# round 2 (views -> objects, step, keypoint), which the first run (224 px, 2000 steps) had not learned.
image_size: 112
language_plan_weight: 0.25
optim:
  steps: 4000
  epochs: null
  warmup_steps: 100
  val_every: 1000
  save_every: 1000
