#!/usr/bin/env bash
# Lay the committed results out as the paper's tables and figures, judge its claims, and
# measure what they cost; then write the verdicts into README.md and docs/report.md.
# Usage: bash reproduce/recipes/make_report.sh   (reads results/; writes results/report/, and the
# marked verdict blocks of README.md and docs/report.md)
# Every cell says how many environment changes x seeds it averages (R x S).
# The sets (results/protocol holds them side by side; --changes/--seeds pick one):
#   development  changes 0-9 x 3 seeds   (every default and remedy was chosen on these)
#   held-out     changes 10-19 x 3 seeds (no default was chosen on them)
#   selection    changes 0-48 x seed 0   (Cases I and II; Case II again at 500 generations)
#   Table VII    the robots at the paper's velocities, changes 0-9 x 3 seeds
#   earlier      the robots at the authors' velocity distribution, 10 x 1
#   authors' tasks  Tables IV, II and VI on the authors' navigation tasks, 10 x 3
#                (results/navigation/authors-tasks: run_like_authors.sh navigation)
set -euo pipefail
cd "$(dirname "$0")/../.."
p=results/protocol; a=results/locomotion/authors-10x1; tasks=results/navigation/authors-tasks/protocol; out=results/report
mkdir -p "$out"
c1="1=$p/case1"; c2="2=$p/case2"; c3="3=$p/case3"; disc="1-disc=$p/case1-disc"
robots="swimmer=$p/caseswimmer hopper=$p/casehopper halfcheetah=$p/casehalfcheetah"
earlier="swimmer=$a/caseswimmer hopper=$a/casehopper halfcheetah=$a/casehalfcheetah"
dev="--changes 0-9 --seeds 3"; held="--changes 10-19 --seeds 3"
table() {  # table N FLAGS TAG=DIR ...: the command, then its table
  local n=$1 flags=$2; shift 2
  echo; echo "\`python -m reproduce.reading.tables --table $n $flags $*\`"; echo
  # shellcheck disable=SC2086
  python -m reproduce.reading.tables --table "$n" $flags "$@"
}
{
  echo "# Our results laid out as the paper's tables"
  echo
  echo "Made by \`bash reproduce/recipes/make_report.sh\` on $(date -u +%Y-%m-%d) on $(uname -srm), $(nproc) cores."
  echo "A cell: mean +- standard error over environment changes (R x S = changes x seeds; a baseline's"
  echo "cell also says how many universal policies it starts from); bold: best mean in the column."
  echo "The rule that decides every verdict: docs/report.md, \"How a verdict is decided\"."
  echo; echo "## The development set: changes 0-9 x 3 seeds"
  echo; echo "Every default and remedy of this project was chosen looking at these runs (seed 0 of each)."
  for t in "2 $c1 $c2" "3 $c1 $disc" "4 $c1 $c2" "6 $c3"; do
    set -- $t; n=$1; shift
    echo; echo "### Table $n"; table "$n" "$dev" "$@"
  done
  echo; echo "## The held-out set: changes 10-19 x 3 seeds"
  echo; echo "No default was chosen on these environment changes (the same code and settings)."
  for t in "4 $c1 $c2" "6 $c3"; do
    set -- $t; n=$1; shift
    echo; echo "### Table $n, held out"; table "$n" "$held" "$@"
  done
  echo; echo "## Table VII: the robots at the paper's velocities, changes 0-9 x 3 seeds"
  echo; echo "Two views of each robot: ours (every adaptation generation) and as the paper aggregated"
  echo "(Swimmer: the first 100 generations minus 50; Hopper, HalfCheetah: the first 200, which is"
  echo "all of ours: one column)."
  if [[ -d $p/caseswimmer && -d $p/casehopper && -d $p/casehalfcheetah ]]; then table 7 "$dev" $robots
  else echo; echo "(not run yet: \`bash reproduce/recipes/run_protocol.sh 7\`)"; fi
  echo; echo "## On the authors' navigation tasks, changes 0-9 x 3 seeds"
  echo; echo "Run r takes row r of the authors' tasks.npy and their M_1 (--tasks authors); Case III also"
  echo "their puddle rule (--puddle-rule point). Ours, on drawn tasks, are the development set above."
  # each table once its first files are in (a cell says how many runs it has: R x S)
  for t in "4 case1/case1_qu 1=$tasks/case1 2=$tasks/case2" "2 case1/case1_robust 1=$tasks/case1 2=$tasks/case2" "6 case3/case3_mix 3=$tasks/case3"; do
    set -- $t; k=$1 first=$2; shift 2
    echo; echo "### Table $k, the authors' tasks"
    if compgen -G "$tasks/${first}_change*.json" > /dev/null; then table "$k" "$dev" "$@"
    else echo; echo "(not run yet: \`bash reproduce/recipes/run_like_authors.sh navigation\`)"; fi
  done
  echo; echo "## Table VII, the earlier set: the authors' velocity distribution, changes 0-9 x 1 seed"
  table 7 "" $earlier
  echo; echo "## Table 5"; echo
  echo "\`python run.py --table 5 --out results\` (run with every other job on the machine frozen)"; echo
  tail -n +3 $p/table5/table5.md
  echo; echo "## What selection can do to the navigation tables"; echo
  sel="$c1 $c2"
  [[ -d results/case2-500gen/protocol/case2 ]] && sel="$sel 2=results/case2-500gen/protocol/case2"
  echo "\`python -m reproduce.reading.selection $sel\`"; echo
  python -m reproduce.reading.selection $sel
  echo; echo "## The paper's claims, judged"; echo
  python -m reproduce.reading.verdicts | sed '1d;$d'
  echo; echo "## What it cost"; echo
  echo "\`python -m reproduce.speed.cost\` (from the protocol's logs results/protocol/table*.log and its results files)"; echo
  python -m reproduce.speed.cost
} > "$out/tables.md"
python -m reproduce.reading.tables --figure 3 "$out/figure3.png" $dev $c1 $c2
python -m reproduce.reading.tables --figure 4 "$out/figure4.png" $dev $disc
python -m reproduce.reading.tables --figure 5 "$out/figure5.png" $dev $c1 $c2
python -m reproduce.reading.tables --figure 7 "$out/figure7.png" $dev $c3
if [[ -d $p/caseswimmer && -d $p/casehopper && -d $p/casehalfcheetah ]]; then figures=$robots; else figures=$earlier; fi
python -m reproduce.reading.tables --figure 9 "$out/figure9.png" $dev $figures
python -m reproduce.reading.tables --figure 10 "$out/figure10.png" $dev $figures
{
  echo; echo "## Figures"; echo
  echo "figure{3,4,5,7}.png: the development set (changes 0-9 x 3 seeds), 95% bootstrap bands over changes;"
  echo "figure{9,10}.png: $([[ $figures == "$robots" ]] && echo "Table VII at the paper's velocities" || echo "the earlier robots set (the authors' velocity distribution, 10 x 1), until Table VII at the paper's velocities is run")."
} >> "$out/tables.md"
python -m reproduce.reading.verdicts --write
echo "wrote $out/tables.md, $out/figure{3,4,5,7,9,10}.png and the verdict blocks of README.md and docs/report.md"
