#!/usr/bin/env bash
# CLAP and RVT-2 on the whole of GemBench on 2 CPU cores, under the clean protocol (docs/benchmark.md): the data
# are the 31 training variations' only (Table 4's low-data row: 10 demonstrations each), validation is seed 100,
# and the four policies are scored on all 92 variations, L1 to L4, at test seed 200.
# The four evaluations take hours on 2 cores (long-horizon episodes run up to 25 planner and actor steps); each
# stage resumes and each evaluation grows by episodes, so the script may be run again, session after session.
#   bash examples/gembench_cpu.sh                       # everything under runs/gembench-cpu
#   OUT=/tmp/g EPISODES=2 OBJECT_SCENES=5 LIBRARY_SCENES=20 PLANNER_STEPS=50 ACTOR_STEPS=50 RVT2_STEPS=50 \
#     EVAL_EPISODES=1 ORACLE_EPISODES=1 bash examples/gembench_cpu.sh   # a smoke run of every stage
# Every stage resumes: rerunning the script skips what is done (collect and evaluate resume; a finished training
# is kept, an interrupted one goes on from its last checkpoint). Each stage's wall time is appended to
# OUT/wall_times.tsv, and OUT/checkpoints.sha256 fingerprints the trained models, so that a rerun on another
# machine can tell whether it rebuilt the same ones before it extends their evaluations.
set -euo pipefail
OUT=${OUT:-runs/gembench-cpu}
EPISODES=${EPISODES:-10}              # demonstrations per training variation (Table 4's low-data row)
OBJECT_SCENES=${OBJECT_SCENES:-60}    # object-position scenes per training variation, from seed 1000 on
LIBRARY_SCENES=${LIBRARY_SCENES:-600} # object-library scenes (training pairings only), from seed 5000 on
VAL_EPISODES=${VAL_EPISODES:-2}       # per training variation at GemBench's validation seed 100
VAL_OBJECT_SCENES=${VAL_OBJECT_SCENES:-10}
IMAGE=${IMAGE:-128}
WORKERS=${WORKERS:-2}
# the 3-task recipe's step counts, which fill about an hour of the 2 cores side by side (RVT-2's two stages cost
# about 1.5 times the actor's per step, so it gets fewer steps in at least the same wall time)
PLANNER_STEPS=${PLANNER_STEPS:-3000}
ACTOR_STEPS=${ACTOR_STEPS:-1800}
RVT2_STEPS=${RVT2_STEPS:-1300}
EVAL_SEED=${EVAL_SEED:-200}
EVAL_EPISODES=${EVAL_EPISODES:-10}    # CLAP and RVT-2, per variation
ORACLE_EPISODES=${ORACLE_EPISODES:-5} # --planner oracle and --actor oracle, per variation

ALL=$(python -c "from clap_core.tasks.levels import L2, L3, L4, TRAIN; print(','.join(TRAIN + L2 + L3 + L4))")

source "$(dirname "$0")/stages.sh"  # timed, train
evaluate() {
  local name=$1 episodes=$2; shift 2
  clap evaluate --tasks "$ALL" --seeds "$EVAL_SEED" --episodes "$episodes" --image-size "$IMAGE" \
    --workers "$WORKERS" --out "$OUT/eval/$name" "$@"
}
collect() { clap collect "$@" --image-size "$IMAGE" --workers "$WORKERS"; }

timed collect-episodes collect "$OUT/data" --level train --episodes-per-variation "$EPISODES"
timed collect-object-scenes collect "$OUT/data" --level train --object-scenes "$OBJECT_SCENES" --seed 1000
timed collect-library-scenes collect "$OUT/data" --library-scenes "$LIBRARY_SCENES" --seed 5000
timed collect-val-episodes collect "$OUT/val" --level train --episodes-per-variation "$VAL_EPISODES" --seed 100
timed collect-val-object-scenes collect "$OUT/val" --level train --object-scenes "$VAL_OBJECT_SCENES" --seed 100

# the three trainings side by side, one torch thread each; should the script stop, the jobs still running stop
# with it and resume on the next run
trap 'kill $(jobs -p) 2>/dev/null || true' EXIT
export OMP_NUM_THREADS=1
timed train-planner train "$OUT/planner" clap finetune-planner "$OUT/data" --val-data "$OUT/val" --steps "$PLANNER_STEPS" & planner=$!
timed train-actor train "$OUT/actor" clap train-actor "$OUT/data" --val-data "$OUT/val" --steps "$ACTOR_STEPS" & actor=$!
timed train-rvt2 train "$OUT/rvt2" clap train-actor "$OUT/data" --val-data "$OUT/val" --baseline rvt2 --steps "$RVT2_STEPS" & rvt2=$!
wait $planner; wait $actor; wait $rvt2
(cd "$OUT" && find planner/model actor/model rvt2/model -type f ! -name '*.tmp*' | sort | xargs sha256sum > checkpoints.sha256)

# a ladder of episode counts, so that a stop at any point leaves every variation measured by all four policies:
# each rung extends CLAP, RVT-2 and the two oracles (--planner oracle scores the actor alone, --actor oracle the
# planner alone) to that many episodes (an evaluation folder grows: only the new episodes run), capped at
# EVAL_EPISODES and ORACLE_EPISODES
for rung in 2 5 10; do
  n=$(( rung < EVAL_EPISODES ? rung : EVAL_EPISODES ))
  oracle_n=$(( rung < ORACLE_EPISODES ? rung : ORACLE_EPISODES ))
  timed "eval-clap-$n" evaluate clap "$n" --policy clap --planner "$OUT/planner" --actor "$OUT/actor"
  timed "eval-rvt2-$n" evaluate rvt2 "$n" --policy rvt2 --checkpoint "$OUT/rvt2"
  timed "eval-planner-oracle-$oracle_n" evaluate planner-oracle "$oracle_n" --policy clap --planner oracle --actor "$OUT/actor"
  timed "eval-actor-oracle-$oracle_n" evaluate actor-oracle "$oracle_n" --policy clap --planner "$OUT/planner" --actor oracle
done
