#!/usr/bin/env bash
# Lay the result sets in results/ out as the paper's tables and figures, and check its claims.
# Usage: bash results/make_report.sh   (reads only; writes results/report/)
# Each column reads one directory of results files (see docs/report.md, "Reproducing the paper" for
# how many environment changes and seeds each holds).
set -euo pipefail
nav=results/navigation; loco=results/locomotion; out=results/report
mkdir -p "$out"
c1="1=$nav/case1/defaults"; c2="2=$nav/case2/defaults"; c3="3=$nav/case3/defaults"
disc="1-disc=$nav/case1/discrepancy"
robots="swimmer=$loco/swimmer hopper=$loco/hopper halfcheetah=$loco/halfcheetah"
{
  echo "# Our results laid out as the paper's tables"
  echo
  echo "Made by \`bash results/make_report.sh\` on $(date -u +%Y-%m-%d) on $(uname -srm), $(nproc) cores."
  echo "A cell: mean +- standard error over environment changes (R x S = changes x seeds); bold: best mean in the column."
  for t in "2 $c1 $c2" "3 $c1 $disc" "4 $c1 $c2" "6 $c3" "7 $robots"; do
    set -- $t
    echo; echo "## Table $1"; echo; echo "\`python tables.py --table $t\`"; echo
    python tables.py --table "$@"
  done
  echo; echo "## Table 5"; echo
  echo "\`python run.py --table 5 --out results\` (run with every other job on the machine frozen)"; echo
  tail -n +3 results/protocol/table5/table5.md
  echo; echo "## The paper's claims, checked"; echo
  echo "\`python claims.py $c1 $c2 $c3 $disc $robots table5=results/protocol/table5\`"; echo
  python claims.py $c1 $c2 $c3 $disc $robots table5=results/protocol/table5
} > "$out/tables.md"
python tables.py --figure 3 "$out/figure3.png" $c1 $c2
python tables.py --figure 4 "$out/figure4.png" $disc
python tables.py --figure 5 "$out/figure5.png" $c1 $c2
python tables.py --figure 7 "$out/figure7.png" $c3
python tables.py --figure 9 "$out/figure9.png" $robots
python tables.py --figure 10 "$out/figure10.png" $robots
echo "wrote $out/tables.md and $out/figure{3,4,5,7,9,10}.png"
