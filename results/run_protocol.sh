#!/usr/bin/env bash
# The paper's protocol at full size (10 environment changes x 3 seeds), one table after
# another, two jobs at once; every finished job is a results file, so rerunning this
# script resumes where it stopped.  Logs: results/protocol/tableN.log
# Usage: bash results/run_protocol.sh [TABLE ...]      (default: 4 3 2 6 7)
set -uo pipefail
cd "$(dirname "$0")/.."
for t in "${@:-4 3 2 6 7}"; do
  for n in $t; do
    echo "== Table $n, $(date -u +%FT%TZ)" >> results/protocol/table$n.log
    nice python run.py --table "$n" --workers 2 --out results >> results/protocol/table$n.log 2>&1
    echo "== Table $n ended with exit code $?, $(date -u +%FT%TZ)" >> results/protocol/table$n.log
  done
done
