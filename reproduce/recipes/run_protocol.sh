#!/usr/bin/env bash
# The paper's protocol at full size, one table after another, two jobs at once; every
# finished job is a results file, so rerunning this script resumes where it stopped.
# Logs: results/protocol/tableN.log (`python -m reproduce.speed.cost` reads them).
# Usage: bash reproduce/recipes/run_protocol.sh [TABLE[:SEEDS] ...]   (default: 4 3 2 6 7; 10 changes
# x 3 seeds each, or x SEEDS: "7:1" runs Table VII's 10 changes with seed 0 only)
set -uo pipefail
cd "$(dirname "$0")/../.."
for t in ${@:-4 3 2 6 7}; do
  n=${t%%:*}; seeds=()
  [[ $t == *:* ]] && seeds=(--seeds "${t#*:}")
  echo "== Table $n ${seeds[*]}, $(date -u +%FT%TZ)" >> results/protocol/table$n.log
  nice python run.py --table "$n" "${seeds[@]}" --workers 2 --out results >> results/protocol/table$n.log 2>&1
  echo "== Table $n ended with exit code $?, $(date -u +%FT%TZ)" >> results/protocol/table$n.log
done
