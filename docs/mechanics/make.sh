#!/bin/bash
# The tables and figures of docs/mechanics.md from the two studies' folders (their run
# scripts are beside this one: run_stress_study.sh, run_eos_study.sh).
#   STRESS=folder of the shock runs (dg*_s?.h5)   EOS=folder of the equation-of-state runs
#   docs/mechanics/make.sh, from the checkout's root
set -e
: "${STRESS:?set STRESS to the folder of the shock runs}" "${EOS:?set EOS to the folder of the equation-of-state runs}"
OUT=$(cd "$(dirname "$0")" && pwd)
R=$PWD/.venv/bin/raftan
TMP=$(mktemp -d)
for f in "$STRESS"/dg*_s?.h5; do
  [ -f "${f%.h5}.json" ] || $R analyze "$f" --json "${f%.h5}.json" > /dev/null
done
.venv/bin/python -m raftan.mechanics "$OUT" "$STRESS"/dg*_s?.json
# From inside the folder, so that the tables name the runs, not where they lie.
cd "$EOS"
A1=$(ls A1*.h5 | grep -v part); A0=$(ls A0*.h5 | grep -v part)
$R eos $A1 $A0 --json "$OUT/eos.json" --plot "$OUT/eos.png" --force > "$OUT/eos_table.txt"
$R eos $(ls A1_*.h5 | grep -v part) --json "$TMP/eos_attraction.json" --force > /dev/null
$R eos $A0 --json "$TMP/eos_plain.json" --force > /dev/null
cd - > /dev/null
.venv/bin/python -m raftan.mechanics --predict "$OUT" "$TMP/eos_attraction.json" "$TMP/eos_plain.json" \
  "$STRESS"/dg*_s?.json
rm -r "$TMP"
