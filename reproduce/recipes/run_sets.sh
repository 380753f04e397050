#!/usr/bin/env bash
# The result sets beyond the paper's protocol, as they were run (two jobs at once; every
# finished job is a results file, so rerunning this script resumes where it stopped):
#   selection  Table IV's methods on changes 0-48 x seed 0 (Cases I and II), for
#              python -m reproduce.reading.selection; its changes 10-19 are also the held-out set's seed 0
#   heldout    Tables IV and VI on changes 10-19 x 3 seeds (changes 0-9 are the protocol's)
#   script500  Case II at the authors' script's 500 generations (novelty window 166), 0-48 x 1
#   fresh      the newref remedy and the paper's novelty on 30 squares of draw seed 1, full length
# Usage: bash reproduce/recipes/run_sets.sh [selection] [heldout] [script500] [fresh]   (default: all, in that order)
set -uo pipefail
cd "$(dirname "$0")/../.."
log() { echo "== $1, $(date -u +%FT%TZ)" >> "$2"; }
for set in ${@:-selection heldout script500 fresh}; do
  case $set in
    selection)
      log "selection: --table 4 --runs 49 --seeds 1" results/protocol/selection.log
      nice python run.py --table 4 --runs 49 --seeds 1 --workers 2 --out results >> results/protocol/selection.log 2>&1 ;;
    heldout)
      for t in 4 6; do
        log "held-out: --table $t --runs 20 --seeds 3" results/protocol/heldout$t.log
        nice python run.py --table $t --runs 20 --seeds 3 --workers 2 --out results >> results/protocol/heldout$t.log 2>&1
      done ;;
    script500)
      mkdir -p results/case2-500gen
      log "Case II at 500 generations" results/case2-500gen/protocol.log
      nice python run.py --case 2 --metric all --runs 49 --seeds 1 --generations 500 --workers 2 \
        --out results/case2-500gen >> results/case2-500gen/protocol.log 2>&1 ;;
    fresh)
      mkdir -p results/escape/fresh
      log "newref and none on 30 squares of draw seed 1, full length" results/escape/fresh/log.txt
      nice python -m reproduce.studies.escape draws --theta seed:0 --n 30 --draw-seed 1 --methods n --full \
        --out results/escape/fresh/n --cache results/escape/cache >> results/escape/fresh/log.txt 2>&1 &
      nice python -m reproduce.studies.escape draws --theta seed:0 --n 30 --draw-seed 1 --methods n --remedy newref --full \
        --out results/escape/fresh/n-newref --cache results/escape/cache >> results/escape/fresh/log.txt 2>&1
      wait ;;
    *) echo "bash reproduce/recipes/run_sets.sh: unknown set $set (selection, heldout, script500, fresh)" >&2; exit 2 ;;
  esac
done
