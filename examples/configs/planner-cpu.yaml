# The tiny planner (Qwen2.5-VL's architecture at toy size, random weights, every weight trained) with the
# pointer head that reads its pixels out of the views (clap_core/planner/pointer.py), refined by per-patch
# offsets, on 2 CPU cores in about
# an hour. 112 px views (16 image tokens a view: about 3x the samples/s of 224 px) cut into 7 px patches merged
# 4 x 4 (the language model reads the same 16 tokens, the pointer a 16 x 16 grid: the keypoint's held-out median
# error halves against 14 px patches, for 1.5x the time a step; bench/results/cpu_recipe/2026-12-18-patch7/), a
# quarter of the language-plan passes (plans are learnt early); the measurements behind the rest are in
# bench/results/planner_grounding/README.md.
model: tiny
image_size: 112
patch_size: 7
pointer_head: true
pointer_weight: 1.0
pointer_offsets: true
language_plan_weight: 0.25
# the object library's scenes (`clap collect --library-scenes`, where the data has them) train the pointer only:
# with their text loss the tiny LM wrote library phrases into its steps for unseen colours (L2 37.5 against 57.5
# without it, bench/results/cpu_recipe/2026-12-18-pointer-library/)
object_library_text_loss: none
val_samples: 48
optim:
  lr: 1.0e-3
  batch_size: 8
  steps: 3000
  epochs: null
  warmup_steps: 100
  val_every: 750
  log_every: 10
  save_every: 500
