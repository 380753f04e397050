#!/usr/bin/env bash
# The pictures in results/pictures (README's figure, docs/report.md's weight telemetry): one
# seed and one environment change each (--seed 0), the paper's settings of the case, one
# worker.  The JSON files hold every number the telemetry pictures draw.  Made 2026-12-13
# (about 58 s, 294 s, 479 s and 259 s on 2 loaded cores).
# Usage: bash reproduce/recipes/pictures.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
P=results/pictures
python -m reproduce.pictures --case 1 --metrics mix n qu --workers 1 --population-generations 0 50 --save $P --quiet
python -m reproduce.pictures --case hopper --metrics mix --workers 1 --population-generations 0 --save $P --quiet
python -m reproduce.pictures --case 2 --metrics n qu mix --workers 1 --population-generations 0 100 300 --save $P --quiet
python -m reproduce.pictures --case 2 --distance l2 --metrics n mix --workers 1 --population-generations 0 100 300 \
  --save $P/case2_l2 --quiet
