# The paper's planner (appendix, Table "hyper-parameters"): Qwen2.5-VL-3B-Instruct, LoRA r=8 alpha=32 on the
# linear layers of the language model and of the vision tower, merger frozen; lr 3e-4, batch 64, one epoch.
# Table 6's "Freeze ViT: False, Freeze Aligner: True, Freeze LLM: False" are ms-swift's flags: under its LoRA
# training freeze_vit false means LoRA adapters on the ViT, not the whole tower trained. `vision: full` trains
# the whole 632 M-parameter tower instead (at lr 3e-4 it risks the pretrained grounding); `frozen` none of it.
# batch_size is per device: 16 x grad_accum 4 = 64 on one GPU; with `accelerate launch` on 4 GPUs set
# grad_accum 1.
model: Qwen/Qwen2.5-VL-3B-Instruct
lora_rank: 8
lora_alpha: 32
vision: lora
gradient_checkpointing: true  # activations at batch 16 otherwise exceed one GPU (bench/results/planner.txt)
image_size: 224
# Table 5's training samples per epoch with the GPU recipe's data (README, bench/recipe_counts.py): 212 template
# paraphrases of each plan (the paper had an LLM paraphrase them; the project's templates stand in), 8 augmented
# draws of every trajectory observation (a pool of 8 per observation)
plan_paraphrases: 212
trajectory_draws: 8
view_draws: 8
optim:
  lr: 3.0e-4
  batch_size: 16
  grad_accum: 4
  epochs: 1.0
  steps: null
  warmup_steps: 100
  val_every: 1000
  log_every: 10
