#!/usr/bin/env bash
# The robots with the authors' goal velocities (--goal-velocities authors), beside the
# uniform draws of results/run_locomotion.sh on the same seeds: what the task distribution
# does to the returns and to the ranking (issue on the full protocol, Table VII).
#   bash results/run_velocities.sh FIRST_SEED LAST_SEED [ROBOT ...]
set -euo pipefail
first=$1; last=$2; shift 2
robots=${*:-swimmer hopper halfcheetah}
for robot in $robots; do
  for seed in $(seq "$first" "$last"); do
    python run.py --case "$robot" --metric all --goal-velocities authors --seed "$seed" --quiet \
      --workers 1 --out "results/locomotion/velocities-authors/$robot" --cache results/locomotion/cache
  done
done
