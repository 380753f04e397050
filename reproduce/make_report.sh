#!/usr/bin/env bash
# Lay the protocol's results (results/protocol, made by `bash reproduce/run_protocol.sh`, i.e.
# `python run.py --table N --out results`) out as the paper's tables and figures, check its
# claims, and measure what they cost.
# Usage: bash reproduce/make_report.sh   (reads only; writes results/report/)
# Every cell says how many environment changes x seeds it averages (R x S).
set -euo pipefail
p=results/protocol; out=results/report
mkdir -p "$out"
c1="1=$p/case1"; c2="2=$p/case2"; c3="3=$p/case3"; disc="1-disc=$p/case1-disc"
a=results/locomotion/authors-10x1
robots="swimmer=$a/caseswimmer hopper=$a/casehopper halfcheetah=$a/casehalfcheetah"
{
  echo "# Our results laid out as the paper's tables"
  echo
  echo "Made by \`bash reproduce/make_report.sh\` on $(date -u +%Y-%m-%d) on $(uname -srm), $(nproc) cores."
  echo "A cell: mean +- standard error over environment changes (R x S = changes x seeds); bold: best mean in the column."
  for t in "2 $c1 $c2" "3 $c1 $disc" "4 $c1 $c2" "6 $c3" "7 $robots"; do
    set -- $t
    echo; echo "## Table $1"; echo; echo "\`python -m reproduce.tables --table $t\`"; echo
    python -m reproduce.tables --table "$@"
  done
  echo; echo "## Table 5"; echo
  echo "\`python run.py --table 5 --out results\` (run with every other job on the machine frozen)"; echo
  tail -n +3 results/protocol/table5/table5.md
  echo; echo "## The paper's claims, checked"; echo
  echo "\`python -m reproduce.claims $c1 $c2 $c3 $disc $robots table5=results/protocol/table5\`"; echo
  python -m reproduce.claims $c1 $c2 $c3 $disc $robots table5=results/protocol/table5
  echo; echo "## What it cost"; echo
  echo "\`python -m reproduce.cost\` (from the protocol's logs results/protocol/table*.log and its results files)"; echo
  python -m reproduce.cost
} > "$out/tables.md"
python -m reproduce.tables --figure 3 "$out/figure3.png" $c1 $c2
python -m reproduce.tables --figure 4 "$out/figure4.png" $disc
python -m reproduce.tables --figure 5 "$out/figure5.png" $c1 $c2
python -m reproduce.tables --figure 7 "$out/figure7.png" $c3
python -m reproduce.tables --figure 9 "$out/figure9.png" $robots
python -m reproduce.tables --figure 10 "$out/figure10.png" $robots
echo "wrote $out/tables.md and $out/figure{3,4,5,7,9,10}.png"
