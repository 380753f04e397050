#!/usr/bin/env bash
# The baseline runs behind README.md's Tables II and III (Cases I, II, discrepancy).
# Usage: bash results/run_baselines.sh CASE FIRST_SEED LAST_SEED [--discrepancy]
# Seed s uses the same M_1 -> M_2 as IW-IES's seed s in results/navigation/case*/defaults,
# so the four baselines land beside the five IW-IES variants there.  With --discrepancy
# (Case I only) all nine methods run into results/navigation/case1/discrepancy.
set -euo pipefail
case=$1; first=$2; last=$3; disc=${4:-}
out=results/navigation/case$case
for seed in $(seq "$first" "$last"); do
  if [ "$disc" = "--discrepancy" ]; then
    python run.py --case "$case" --discrepancy --metric all --baseline all --seed "$seed" --quiet \
      --out "$out/discrepancy" --cache "$out/cache"
  else
    python run.py --case "$case" --baseline all --seed "$seed" --quiet --out "$out/defaults" --cache "$out/cache"
  fi
done
