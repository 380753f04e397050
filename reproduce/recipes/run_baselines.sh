#!/usr/bin/env bash
# The baseline runs behind docs/report.md's Tables II, III and VII.
# Usage: bash reproduce/recipes/run_baselines.sh CASE FIRST_SEED LAST_SEED [--discrepancy]
#   CASE: 1, 2, 3 (navigation) or swimmer, hopper, halfcheetah (locomotion).
# Seed s uses the same M_1 -> M_2 as IW-IES's seed s in results/navigation/case*/defaults
# (results/locomotion/ROBOT for the robots), so the four baselines land beside the five
# IW-IES variants there.  With --discrepancy (Case I only) all nine methods run into
# results/navigation/case1/discrepancy.
set -euo pipefail
cd "$(dirname "$0")/../.."
case=$1; first=$2; last=$3; disc=${4:-}
robot=()
if [[ "$case" =~ ^[0-9]+$ ]]; then
  out=results/navigation/case$case/defaults; cache=results/navigation/case$case/cache
else
  out=results/locomotion/$case; cache=results/locomotion/cache
  robot=(--goal-velocities uniform)      # these result sets drew v_g uniformly
fi
for seed in $(seq "$first" "$last"); do
  if [ "$disc" = "--discrepancy" ]; then
    python run.py --case "$case" --discrepancy --metric all --baseline all --seed "$seed" --quiet \
      --out "results/navigation/case$case/discrepancy" --cache "$cache"
  else
    python run.py --case "$case" --baseline all "${robot[@]}" --seed "$seed" --quiet --out "$out" --cache "$cache"
  fi
done
