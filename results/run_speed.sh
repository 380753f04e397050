#!/usr/bin/env bash
# The measurements behind results/speed.txt and docs/speed.md, one after
# another (about 10 minutes).  Run it on an idle machine:
#   bash results/run_speed.sh 2>&1 | tee -a results/speed.txt
set -euo pipefail
run() { echo "\$ $*"; "$@"; echo; }
echo "## $(date) $(uptime)"
echo "# $(python -c 'import platform, numpy, mujoco, pymunk; print("Python", platform.python_version(), "numpy", numpy.__version__, "mujoco", mujoco.__version__, "pymunk", pymunk.version)')"
run python benchmark.py
run python benchmark.py --robots swimmer hopper halfcheetah --cases
run python benchmark.py --shares --cases
run python benchmark.py --machine --cases
run python benchmark.py --ray halfcheetah --cases
run python benchmark.py --protocol --cases
