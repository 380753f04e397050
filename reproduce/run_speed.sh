#!/usr/bin/env bash
# The measurements behind results/speed.txt and docs/speed.md, one after
# another (about 10 minutes).  Run it on an idle machine:
#   bash reproduce/run_speed.sh 2>&1 | tee -a results/speed.txt
set -euo pipefail
run() { echo "\$ $*"; "$@"; echo; }
echo "## $(date) $(uptime)"
echo "# $(python -c 'import platform, numpy, mujoco, pymunk; print("Python", platform.python_version(), "numpy", numpy.__version__, "mujoco", mujoco.__version__, "pymunk", pymunk.version)')"
run python -m reproduce.benchmark
run python -m reproduce.benchmark --robots swimmer hopper halfcheetah --cases
run python -m reproduce.benchmark --shares --cases
run python -m reproduce.benchmark --machine --cases
run python -m reproduce.benchmark --ray halfcheetah --cases
run python -m reproduce.benchmark --protocol --cases
