#!/usr/bin/env bash
# Like for like with the authors' runs (issue "Like for like"): the studies as they are run.
# Every finished run is a results file and every command resumes (--resume, or the
# protocol's own), so rerunning this script goes on where it stopped.  Two cores each.
#   ranges  the baselines' pre-training range and strength, Hopper and HalfCheetah, changes
#           0-9 x seed 0 (universal seed 0), against the seed-0 files of U(0.3, 0.7) at lr 1e-2
#           (HalfCheetah: the protocol's; Hopper: like-authors/u0.3-0.7, Table VII's until the
#           chosen setting replaced them): the authors' per-baseline lines (--train-velocities authors; only the
#           baselines whose line differs: Hopper SO-CMA, HalfCheetah Hist and SO-CMA), the
#           authors' lines at their lr 1e-3, and U(0.5, 1.0) (Hopper) / U(0.5, 2.0) (HalfCheetah)
#   start   one start state per run (--episode-start fixed): the four baselines, Hopper (over
#           U(0.5, 1.0), the chosen setting) and HalfCheetah, 10 changes x seed 0 (universal
#           seed 0), against the protocol's seed-0 files; then FS, CA and the three variants,
#           the three robots, 10 changes x 3 seeds
#   navigation  Tables IV, II and VI on the authors' navigation tasks (--tasks authors; Case III
#           also with their puddle rule, --puddle-rule point), 10 changes x 3 seeds: all nine
#           methods on each case (Table II: the baselines of Cases I and II)
#   puddle  the puddle rule alone: Case III's FS, CA and the three variants on the authors' tasks
#           with our puddle rule (segment), 10 changes x 3 seeds, beside Table VI's files there
#           (--puddle-rule point), into results/navigation/authors-tasks/segment
#   torso   HalfCheetah's five IW-IES methods with the authors' torso position (--torso xpos),
#           10 changes x 1 seed, against the protocol's seed-0 files
#   chosen  the setting the range study picks, at the protocol's 10 changes x 3 seeds with
#           each seed's own universal policy (three per cell): Hopper's four baselines over
#           U(0.5, 1.0) at lr 1e-2 (HalfCheetah keeps U(0.3, 0.7): its cells are the protocol's).
#           Seed 0's universal policies are the range study's (same cache keys).  Hopper's
#           default since 2026-12-21: its files moved to results/protocol/casehopper, Table VII's
# Usage: bash reproduce/recipes/run_like_authors.sh [ranges] [start] [navigation] [puddle] [torso] [chosen]
#        (default: ranges start navigation puddle torso, in order)
set -uo pipefail
cd "$(dirname "$0")/../.."
D=results/locomotion/like-authors
log() { mkdir -p "$(dirname "$2")"; echo "== $1, $(date -u +%FT%TZ)" >> "$2"; }
baselines() {   # robot, folder under $D, baseline or all, extra flags...
  local robot=$1 out=$D/$2 which=$3; shift 3
  local runlog=$(dirname "$out")/run.log
  log "$robot $which $* -> $out" $runlog
  for r in 0 1 2 3 4 5 6 7 8 9; do
    nice python run.py --case "$robot" --baseline "$which" --metric none --seed $r --universal-seed 0 \
      --workers 2 --resume --quiet --out "$out" "$@" >> $runlog 2>&1 || return 1
  done
}
for set in ${@:-ranges start navigation puddle torso}; do
  case $set in
    ranges)
      # (the wide ranges' SO-CMA is the authors' line: Hopper U(0.5, 1.0), HalfCheetah U(0.5, 2.0))
      baselines hopper ranges/authors so-cma --train-velocities authors || exit 1
      for b in hist so-cma; do baselines halfcheetah ranges/authors $b --train-velocities authors || exit 1; done
      for b in robust es-maml hist; do baselines hopper ranges/u0.5-1.0 $b --train-velocities 0.5,1.0 || exit 1; done
      for b in robust es-maml hist; do baselines halfcheetah ranges/u0.5-2.0 $b --train-velocities 0.5,2.0 || exit 1; done
      baselines hopper ranges/authors-lr1e-3 all --train-velocities authors --pretrain-lr 1e-3 || exit 1
      baselines halfcheetah ranges/authors-lr1e-3 all --train-velocities authors --pretrain-lr 1e-3 || exit 1 ;;
    start)
      # the baselines first (they answer whether the start moves their cells, in under an hour)
      mkdir -p $D/start/baselines/cache     # the universal policies do not depend on the start: reuse them
      for f in $D/ranges/u0.5-1.0/cache/universal-*-casehopper-*.npz $D/ranges/authors/cache/universal-so-cma-casehopper-*.npz \
               results/protocol/cache/universal-*-casehalfcheetah-*.npz; do
        [ -e "$f" ] && cp -n "$f" $D/start/baselines/cache/
      done
      baselines hopper start/baselines all --episode-start fixed --train-velocities 0.5,1.0 || exit 1
      baselines halfcheetah start/baselines all --episode-start fixed || exit 1
      for robot in swimmer hopper halfcheetah; do
        log "$robot --metric all --episode-start fixed, 10 x 3" $D/start/run.log
        nice python run.py --case $robot --metric all --runs 10 --seeds 3 --episode-start fixed --workers 2 \
          --out $D/start >> $D/start/run.log 2>&1 || exit 1
      done ;;
    navigation)
      log "--table 4 --tasks authors, 10 x 3" results/navigation/authors-tasks/run.log
      nice python run.py --table 4 --tasks authors --workers 2 --out results/navigation/authors-tasks \
        >> results/navigation/authors-tasks/run.log 2>&1 || exit 1
      log "--table 2 --tasks authors, 10 x 3" results/navigation/authors-tasks/run.log
      nice python run.py --table 2 --tasks authors --workers 2 --out results/navigation/authors-tasks \
        >> results/navigation/authors-tasks/run.log 2>&1 || exit 1
      log "--table 6 --tasks authors --puddle-rule point, 10 x 3" results/navigation/authors-tasks/run.log
      nice python run.py --table 6 --tasks authors --puddle-rule point --workers 2 \
        --out results/navigation/authors-tasks >> results/navigation/authors-tasks/run.log 2>&1 || exit 1 ;;
    puddle)
      log "--case 3 --metric all --tasks authors (segment), 10 x 3" results/navigation/authors-tasks/segment/run.log
      nice python run.py --case 3 --metric all --runs 10 --seeds 3 --tasks authors --workers 2 \
        --out results/navigation/authors-tasks/segment >> results/navigation/authors-tasks/segment/run.log 2>&1 || exit 1 ;;
    torso)
      log "halfcheetah --metric all --torso xpos, 10 x 1" $D/torso/run.log
      nice python run.py --case halfcheetah --metric all --runs 10 --seeds 1 --torso xpos --workers 2 \
        --out $D/torso >> $D/torso/run.log 2>&1 || exit 1 ;;
    chosen)
      C=$D/chosen/protocol
      mkdir -p $C/cache
      for f in $D/ranges/u0.5-1.0/cache/universal-*-casehopper-*.npz $D/ranges/authors/cache/universal-so-cma-casehopper-*.npz; do
        [ -e "$f" ] && cp -n "$f" $C/cache/
      done
      log "hopper --baseline all --train-velocities 0.5,1.0, 10 x 3" $D/chosen/run.log
      nice python run.py --case hopper --baseline all --metric none --runs 10 --seeds 3 --train-velocities 0.5,1.0 \
        --workers 2 --out $D/chosen >> $D/chosen/run.log 2>&1 || exit 1 ;;
    *) echo "bash reproduce/recipes/run_like_authors.sh: unknown set $set (ranges, start, navigation, puddle, torso, chosen)" >&2; exit 2 ;;
  esac
done
