#!/bin/bash
# The escape study's runs, in priority order, one at a time on one core (nice 5, 1 worker).
# Every command resumes (skips finished result files).
# Usage: bash reproduce/recipes/escape_queue.sh AUTHORS_THETA.npz  (the authors' published Case II
# theta*, layout: theta (d,), b_star (H, 2), tasks (10, 2); the steps that need it are skipped without it)
cd "$(dirname "$0")/../.." || exit 1
# compute.pids holds this script's PID and the running python's (for SIGSTOP / SIGCONT).
E=run_
run_() { nice -n 5 python -m reproduce.studies.escape "$@" & local pid=$!; printf '%s\n%s\n' $$ $pid > compute.pids; wait $pid; }
D=results/escape
A=${1:-}
cases() {   # cases REMEDY-OR-LABEL [escape.py flags]: Case I (run.py seeds 0-9) and the complex case (0-4)
  local name=$1; shift
  $E cases --case 1 --seeds 0-9 --methods n,mix --out $D/case1/$name --quiet "$@"
  $E cases --case 3 --seeds 0-4 --methods n,mix --out $D/case3/$name --quiet "$@"
}
[ -f $D/trap/seed0/trap.json ] || $E trap --theta seed:0 --n 2000 --out $D/trap/seed0 --quiet
[ -n "$A" ] && [ ! -f $D/trap/authors/trap.json ] && $E trap --theta "$A" --label authors --n 2000 --out $D/trap/authors --quiet
$E draws --theta seed:0 --n 30 --methods n --out $D/draws/seed0/n
$E draws --theta seed:0 --n 30 --methods n --remedy sigma --out $D/draws/seed0/n-sigma
$E draws --theta seed:0 --n 30 --methods n --remedy newref --out $D/draws/seed0/n-newref
cases none
cases sigma --remedy sigma
cases newref --remedy newref
$E draws --theta seed:0 --n 30 --methods n --decay-n 0.16667 --out $D/draws/seed0/n-window166
cases window166 --decay-n 0.16667
$E draws --theta seed:0 --n 30 --methods mix --remedy newref --out $D/draws/seed0/mix-newref
$E draws --theta seed:0 --n 30 --methods n --remedy sigma+newref --out $D/draws/seed0/n-sigma+newref
cases sigma+newref --remedy sigma+newref
$E map --theta seed:0 --grid 4 --seeds 0 --methods ca,n,mix --out $D/map/seed0
[ -n "$A" ] && $E draws --theta "$A" --label authors --squares-from "$A" --methods n,ca \
  --generations 500 --out $D/rows/authors
$E map --theta seed:0 --grid 4 --seeds 0 --methods n --remedy newref --out $D/map/seed0-newref
[ -n "$A" ] && $E draws --theta "$A" --label authors --n 30 --methods n --remedy newref --out $D/draws/authors/n-newref
echo queue done
