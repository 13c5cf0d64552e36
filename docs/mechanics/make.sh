#!/bin/bash
# The tables and figures of docs/mechanics.md from the two studies' folders (their run
# scripts are beside this one: run_stress_study.sh, run_eos_study.sh).
#   STRESS=folder of the shock runs (dg*_s?.h5)   EOS=folder of the equation-of-state runs
set -e
STRESS=${STRESS:-/tmp/s34/study}
EOS=${EOS:-/tmp/s34/eos/runs}
OUT=$(dirname "$0")
R=.venv/bin/raftan
for f in "$STRESS"/dg*_s?.h5; do
  [ -f "${f%.h5}.json" ] || $R analyze "$f" --json "${f%.h5}.json" > /dev/null
done
.venv/bin/python -m raftan.mechanics "$OUT" "$STRESS"/dg*_s?.json
A1=$(ls "$EOS"/A1*.h5 | grep -v part); A0=$(ls "$EOS"/A0*.h5 | grep -v part)
$R eos $A1 $A0 --json "$OUT/eos.json" --plot "$OUT/eos.png" --force > "$OUT/eos_table.txt"
$R eos $(ls "$EOS"/A1_*.h5 | grep -v part) --json "${TMPDIR:-/tmp}/eos_attraction.json" --force > /dev/null
$R eos $A0 --json "${TMPDIR:-/tmp}/eos_plain.json" --force > /dev/null
.venv/bin/python -m raftan.mechanics --predict "$OUT" "${TMPDIR:-/tmp}/eos_attraction.json" "${TMPDIR:-/tmp}/eos_plain.json" \
  "$STRESS"/dg*_s?.json
