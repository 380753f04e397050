#!/usr/bin/env bash
# The navigation runs behind docs/report.md's results tables (Cases I and II).
# Usage: bash reproduce/run_navigation.sh CASE FIRST_SEED LAST_SEED
# Each seed is one independent environment change (its own M_1, M_2 and ES noise).
# defaults/: --metric all with the defaults; literal/: IW-IES-Mix with eq. (18) as printed;
# paper/: the paper's temperature rule (rho += delta_rho) for the three weighted variants.
set -euo pipefail
case=$1; first=$2; last=$3
out=results/navigation/case$case
for seed in $(seq "$first" "$last"); do
  python run.py --case "$case" --metric all --seed "$seed" --quiet --out "$out/defaults" --cache "$out/cache"
  python run.py --case "$case" --metric mix --compare none --mixing literal --seed "$seed" --quiet --out "$out/literal" --cache "$out/cache"
  for metric in n qu mix; do
    python run.py --case "$case" --metric "$metric" --compare none --schedule paper --seed "$seed" --quiet --out "$out/paper" --cache "$out/cache"
  done
done
