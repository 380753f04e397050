#!/usr/bin/env bash
# Eq. (13) with the raw returns as f (as printed) instead of the authors' rank utility.
# Usage: bash reproduce/run_navigation_fitness.sh CASE FIRST_SEED LAST_SEED
set -euo pipefail
case=$1; first=$2; last=$3
out=results/navigation/case$case
for seed in $(seq "$first" "$last"); do
  for metric in ca qu mix; do
    python run.py --case "$case" --metric "$metric" --compare none --fitness return --seed "$seed" --quiet --out "$out/return" --cache "$out/cache"
  done
done
