#!/usr/bin/env bash
# The navigation runs behind docs/report.md's results tables (Cases I and II), by variant:
#   defaults  --metric all with the defaults (defaults/); IW-IES-Mix with eq. (18) as printed
#             (literal/); the paper's temperature rule rho += delta_rho for -N, -Qu, -Mix (paper/)
#   distance  novelty with eq. (14) read literally, the L2 norm of the whole trace (l2/)
#   fitness   eq. (13) with the raw returns as f, as printed, for CA, -Qu, -Mix (return/)
# Usage: bash reproduce/recipes/run_navigation.sh VARIANT CASE FIRST_SEED LAST_SEED
# Each seed is one independent environment change (its own M_1, M_2 and ES noise).
set -euo pipefail
cd "$(dirname "$0")/../.."
variant=$1; case=$2; first=$3; last=$4
out=results/navigation/case$case
run() { python run.py --case "$case" --seed "$seed" --quiet --cache "$out/cache" "$@"; }
for seed in $(seq "$first" "$last"); do
  case $variant in
    defaults)
      run --metric all --out "$out/defaults"
      run --metric mix --compare none --mixing literal --out "$out/literal"
      for metric in n qu mix; do run --metric "$metric" --compare none --schedule paper --out "$out/paper"; done ;;
    distance)
      for metric in n mix; do run --metric "$metric" --compare none --distance l2 --out "$out/l2"; done ;;
    fitness)
      for metric in ca qu mix; do run --metric "$metric" --compare none --fitness return --out "$out/return"; done ;;
    *) echo "bash reproduce/recipes/run_navigation.sh: unknown variant $variant (defaults, distance, fitness)" >&2; exit 2 ;;
  esac
done
