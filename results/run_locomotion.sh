#!/usr/bin/env bash
# The locomotion runs behind docs/report.md's Table VII comparison.
# Usage: bash results/run_locomotion.sh FIRST_SEED LAST_SEED [ROBOT ...]
# Each seed is one independent environment change: its own v_g before and after, and noise.
set -euo pipefail
first=$1; last=$2; shift 2
robots=${*:-swimmer hopper halfcheetah}
for robot in $robots; do
  for seed in $(seq "$first" "$last"); do
    python run.py --case "$robot" --metric all --goal-velocities uniform --seed "$seed" --quiet \
      --out "results/locomotion/$robot" --cache results/locomotion/cache
  done
done
