#!/bin/bash
# The escape study's runs, in priority order, one at a time on one core (nice 5, 1 worker).
# Every command resumes (skips finished result files).  Usage: bash results/escape_queue.sh [AUTHORS_THETA.npz]
cd "$(dirname "$0")/.." || exit 1
E="nice -n 5 python escape.py"
D=results/escape
A=${1:-}
$E trap --theta seed:0 --n 2000 --out $D/trap/seed0 --quiet
[ -n "$A" ] && $E trap --theta "$A" --label authors --n 2000 --out $D/trap/authors --quiet
$E draws --theta seed:0 --n 30 --methods n --out $D/draws/seed0/n
$E draws --theta seed:0 --n 30 --methods n --remedy sigma --out $D/draws/seed0/n-sigma
$E draws --theta seed:0 --n 30 --methods n --remedy newref --out $D/draws/seed0/n-newref
for c in 1 3; do
  S=$([ $c = 1 ] && echo 0-9 || echo 0-4)
  $E cases --case $c --seeds $S --methods n,mix --out $D/case$c/none --quiet
  $E cases --case $c --seeds $S --methods n,mix --remedy sigma --out $D/case$c/sigma --quiet
  $E cases --case $c --seeds $S --methods n,mix --remedy newref --out $D/case$c/newref --quiet
  $E cases --case $c --seeds $S --methods n,mix --decay-n 0.16667 --out $D/case$c/window166 --quiet
done
$E draws --theta seed:0 --n 30 --methods n --decay-n 0.16667 --out $D/draws/seed0/n-window166
$E draws --theta seed:0 --n 30 --methods n --remedy knn --out $D/draws/seed0/n-knn
for c in 1 3; do
  S=$([ $c = 1 ] && echo 0-9 || echo 0-4)
  $E cases --case $c --seeds $S --methods n,mix --remedy knn --out $D/case$c/knn --quiet
done
$E map --theta seed:0 --grid 5 --seeds 0 --methods n,mix,ca --out $D/map/seed0
$E draws --theta seed:0 --n 30 --methods ca --out $D/draws/seed0/ca
[ -n "$A" ] && $E draws --theta "$A" --label authors --n 30 --methods n --out $D/draws/authors/n
echo queue done
