#!/usr/bin/env bash
# The scripted expert on all 92 variations: GemBench's five test seeds, two episodes each (10 scenes per
# variation). Each level's results.jsonl, summary.json and success.png land in bench/results/expert/<level>/.
set -euo pipefail
cd "$(dirname "$0")/.."
for level in train l2 l3 l4; do
  clap evaluate --level "$level" --policy expert --seeds 200,300,400,500,600 --episodes 2 \
    --workers "${WORKERS:-2}" --image-size 64 --out "bench/results/expert/$level"
done
