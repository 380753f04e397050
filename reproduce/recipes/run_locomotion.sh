#!/usr/bin/env bash
# The locomotion runs behind docs/report.md's Table VII comparisons: the five IW-IES
# variants per robot and seed, v_g drawn uniformly over the robot's range (the default
# here: results/locomotion/ROBOT) or as the authors' task files (authors:
# results/locomotion/velocities-authors/ROBOT), on the same seeds.
# Usage: bash reproduce/recipes/run_locomotion.sh FIRST_SEED LAST_SEED [uniform|authors] [ROBOT ...]
# Each seed is one independent environment change: its own v_g before and after, and noise.
set -euo pipefail
cd "$(dirname "$0")/../.."
first=$1; last=$2; shift 2
velocities=uniform; sub=""
if [[ "${1:-}" == uniform || "${1:-}" == authors ]]; then velocities=$1; shift; fi
[[ $velocities == authors ]] && sub=velocities-authors/
robots=${*:-swimmer hopper halfcheetah}
for robot in $robots; do
  for seed in $(seq "$first" "$last"); do
    python run.py --case "$robot" --metric all --goal-velocities "$velocities" --seed "$seed" --quiet \
      --out "results/locomotion/$sub$robot" --cache results/locomotion/cache
  done
done
