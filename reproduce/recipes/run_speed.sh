#!/usr/bin/env bash
# The measurements behind results/speed.txt and docs/speed.md, one after
# another (about 10 minutes).  Run it on an idle machine:
#   bash reproduce/recipes/run_speed.sh 2>&1 | tee -a results/speed.txt
set -euo pipefail
cd "$(dirname "$0")/../.."
run() { echo "\$ $*"; "$@"; echo; }
echo "## $(date) $(uptime)"
echo "# $(python -c 'import platform, numpy, mujoco, pymunk; print("Python", platform.python_version(), "numpy", numpy.__version__, "mujoco", mujoco.__version__, "pymunk", pymunk.version)')"
run python -m reproduce.speed.benchmark
run python -m reproduce.speed.benchmark --robots swimmer hopper halfcheetah --cases
run python -m reproduce.speed.benchmark --shares --cases
run python -m reproduce.speed.benchmark --machine --cases
run python -m reproduce.speed.benchmark --ray halfcheetah --cases
run python -m reproduce.speed.benchmark --protocol --cases
