#!/usr/bin/env bash
# Hopper's baselines on the protocol's runs 0-9, seed 0 (--seed r, its v_g the paper's r-th;
# universal seed 0), with one pre-training setting changed, paired against the protocol's
# seed-0 files in results/protocol/casehopper (docs/report.md, "Table VII at the paper's
# velocities (10 x 3)"):
#   train-0-1      the universal policy trained over U(0, 1) instead of U(0.3, 0.7)
#                  -> results/locomotion/hopper-train-0-1 (2026-12-15, 17 min on 2 cores)
#   universal-500  the universal policy pre-trained 500 generations instead of 200
#                  -> results/locomotion/hopper-universal-500 (2026-12-15, 23 min)
# Usage: bash reproduce/recipes/hopper_baselines.sh VARIANT; then read with
#   python -m reproduce.reading.tables --table 7 hopper=results/locomotion/hopper-VARIANT
#   for m in robust so-cma hist es-maml; do python -m reproduce.reading.tables --paired --changes 0-9 \
#     --seeds 1 results/protocol/casehopper $m@results/locomotion/hopper-VARIANT:$m; done
set -euo pipefail
cd "$(dirname "$0")/../.."
case ${1:-} in
  train-0-1) flags=(--train-velocities 0,1) ;;
  universal-500) flags=(--universal-generations 500) ;;
  *) echo "bash reproduce/recipes/hopper_baselines.sh: give a variant: train-0-1 or universal-500" >&2; exit 2 ;;
esac
D=results/locomotion/hopper-$1
for r in 0 1 2 3 4 5 6 7 8 9; do
  python run.py --case hopper --baseline all --metric none --seed $r --universal-seed 0 "${flags[@]}" \
    --workers 2 --resume --out $D --quiet
done
