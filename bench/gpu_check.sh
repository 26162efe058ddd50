#!/usr/bin/env bash
# The paper presets measured on one GPU (under 8 minutes): writes bench/results/gpu.txt.
#   bash bench/gpu_check.sh           # GPU
#   bash bench/gpu_check.sh --tiny    # tiny sizes on the CPU: checks that the script runs (the test suite does)
set -euo pipefail
cd "$(dirname "$0")/.."
exec python bench/gpu_check.py "$@"
