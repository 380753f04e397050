#!/usr/bin/env bash
# Novelty with eq. (14) read literally (L2 norm of the whole trace) instead of eq. (20).
# Usage: bash reproduce/run_navigation_distance.sh CASE FIRST_SEED LAST_SEED
set -euo pipefail
case=$1; first=$2; last=$3
out=results/navigation/case$case
for seed in $(seq "$first" "$last"); do
  for metric in n mix; do
    python run.py --case "$case" --metric "$metric" --compare none --distance l2 --seed "$seed" --quiet --out "$out/l2" --cache "$out/cache"
  done
done
