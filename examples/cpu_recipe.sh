#!/usr/bin/env bash
# CLAP end to end on 2 CPU cores (bench/results/cpu_recipe/2026-12-22-one-sitting/: 70 minutes in one sitting
# with EVAL_EPISODES=5 on an idle 2-core AMD EPYC machine, about 90 at the default 10, whose evaluations cost 38
# more core-minutes; slower cores take longer): collect a small training set of three tasks (8 training
# variations) with 200 object-position scenes per variation and 600 scenes of the object library in the training variations' pairings (what grounds the planner's
# pointer; LIBRARY_SCENES=0 leaves them out), fine-tune the tiny planner, train the tiny actor and the RVT-2
# baseline on the same data, then score CLAP, CLAP with the expert's keypoints (--planner oracle: the actor
# alone), the expert's actions at the planner's keypoints (--actor oracle: the planner alone) and RVT-2 on those
# 8 L1 variations and the 8 L2 variations that give the same tasks new colours.
#   bash examples/cpu_recipe.sh                 # everything under runs/cpu-recipe
#   OUT=/tmp/r EPISODES=5 PLANNER_STEPS=200 ACTOR_STEPS=200 RVT2_STEPS=100 bash examples/cpu_recipe.sh   # quicker
# Every step resumes: rerunning the script skips what is done (collect and evaluate resume; a finished
# training run is kept). An evaluation folder keeps its episode count: other EVAL_EPISODES need another OUT
# or the old OUT/eval moved away. Each stage's wall time is appended to OUT/wall_times.tsv.
set -euo pipefail
OUT=${OUT:-runs/cpu-recipe}
EPISODES=${EPISODES:-10}          # demonstrations per training variation (GemBench's paper setting: 20 or 100)
OBJECT_SCENES=${OBJECT_SCENES:-200}  # per variation, from seed 1000 on: no scene of a test seed (200, 300)
LIBRARY_SCENES=${LIBRARY_SCENES:-600}  # the object library's scenes (training pairings only), from seed 5000 on: the pointer's grounding corpus
IMAGE=${IMAGE:-128}               # camera resolution: 128 px halves rendering against 256 px
WORKERS=${WORKERS:-2}
# what the measured run used; the three trainings share the 2 cores for about an hour (planner 39 min,
# actor 50, RVT-2 61: RVT-2's two stages cost about 1.5 times the actor per step, so it gets fewer steps in at
# least the same time)
PLANNER_STEPS=${PLANNER_STEPS:-3000}
ACTOR_STEPS=${ACTOR_STEPS:-1800}
RVT2_STEPS=${RVT2_STEPS:-1300}
EVAL_SEEDS=${EVAL_SEEDS:-200,300}  # two of GemBench's five test seeds (its protocol: 200-600, 20 episodes each)
EVAL_EPISODES=${EVAL_EPISODES:-10}  # per variation and seed: 320 episodes a policy

L1=push_button+0,push_button+3,push_button+4,pick_up_cup+8,pick_up_cup+9,pick_up_cup+11,slide_block_to_color_target+0,slide_block_to_color_target+1
L2=push_button+13,push_button+15,push_button+17,pick_up_cup+10,pick_up_cup+12,pick_up_cup+13,slide_block_to_color_target+2,slide_block_to_color_target+3

source "$(dirname "$0")/stages.sh"  # timed, train
evaluate() {
  local name=$1; shift
  clap evaluate --tasks "$L1,$L2" --seeds "$EVAL_SEEDS" --episodes "$EVAL_EPISODES" --image-size "$IMAGE" \
    --workers "$WORKERS" --videos 1 --out "$OUT/eval/$name" "$@"
}
timed collect-episodes clap collect "$OUT/data" --tasks "$L1" --episodes-per-variation "$EPISODES" --image-size "$IMAGE" --workers "$WORKERS"
timed collect-object-scenes clap collect "$OUT/data" --tasks "$L1" --object-scenes "$OBJECT_SCENES" --seed 1000 --image-size "$IMAGE" --workers "$WORKERS"
if [ "$LIBRARY_SCENES" -gt 0 ]; then
  timed collect-library-scenes clap collect "$OUT/data" --library-scenes "$LIBRARY_SCENES" --seed 5000 --image-size "$IMAGE" --workers "$WORKERS"
fi
# GemBench's validation seed is 100: held-out episodes and object scenes of the same variations
timed collect-val-episodes clap collect "$OUT/val" --tasks "$L1" --episodes-per-variation 5 --seed 100 --image-size "$IMAGE" --workers "$WORKERS"
timed collect-val-object-scenes clap collect "$OUT/val" --tasks "$L1" --object-scenes 25 --seed 100 --image-size "$IMAGE" --workers "$WORKERS"

# independent runs side by side, one torch thread each; should the script stop (a failed job, Ctrl-C), the jobs
# still running stop with it (background jobs of a script ignore Ctrl-C) and resume on the next run
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
export OMP_NUM_THREADS=1
timed train-planner train "$OUT/planner" clap finetune-planner "$OUT/data" --val-data "$OUT/val" --steps "$PLANNER_STEPS" & planner=$!
timed train-actor train "$OUT/actor" clap train-actor "$OUT/data" --val-data "$OUT/val" --steps "$ACTOR_STEPS" & actor=$!
timed train-rvt2 train "$OUT/rvt2" clap train-actor "$OUT/data" --val-data "$OUT/val" --baseline rvt2 --steps "$RVT2_STEPS" & rvt2=$!
# each evaluation starts as soon as the runs it needs are done, so that no core waits for the slowest training
# (the planner is the first to finish, then the actor, then RVT-2); each wait fails the script if its job failed
wait $planner
timed eval-actor-oracle evaluate actor-oracle --policy clap --planner "$OUT/planner" --actor oracle & actor_oracle=$!
wait $actor
timed eval-clap evaluate clap --policy clap --planner "$OUT/planner" --actor "$OUT/actor" & clap_eval=$!
timed eval-planner-oracle evaluate planner-oracle --policy clap --planner oracle --actor "$OUT/actor" & planner_oracle=$!
wait $rvt2
timed eval-rvt2 evaluate rvt2 --policy rvt2 --checkpoint "$OUT/rvt2" & rvt2_eval=$!
wait $actor_oracle; wait $clap_eval; wait $planner_oracle; wait $rvt2_eval
