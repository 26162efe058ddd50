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
# the object library's scenes (`clap collect --library-scenes`, where the data has them) train the pointer and
# their object names, not their digits (with every token trained the tiny LM wrote library phrases into its steps,
# bench/results/cpu_recipe/2026-12-18-pointer-library/); spaces are tokens of their own, so that "olive" is one
# token in a name and in an instruction; and half the round-1 conversations have their colours redrawn (never to
# a test variation's), so that the plan copies the task's colour: L2 60.0 against 50.6 with neither, RVT-2 53.1
# (bench/results/cpu_recipe/2026-12-18-recolour/)
object_library_text_loss: names
tokenizer_spaces: apart
plan_recolour: 0.5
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
