#!/bin/bash
# Stress study: default.ini at R_sys 100 d, phi_init 0.3, run.stress, dgamma x seed.
# Usage: docs/mechanics/run_stress_study.sh FOLDER (from the checkout root; RAFTBOX: the binary).
B=$(realpath "${RAFTBOX:-./raftbox}")
P=$(realpath params/default.ini)
mkdir -p "$1" && cd "$1"
for dg in 3 24 1.5 12 6 18; do for s in 1 2; do
  out=dg${dg}_s${s}.h5
  [ -f $out ] && continue
  nice -n 10 $B "$P" --set system.radius=100 --set surfactant.dgamma=$dg --set system.seed=$s \
    --set run.stress=true --set run.frames=120 --threads 1 --quiet -o $out.tmp.h5 && mv $out.tmp.h5 $out
  echo "$(date -u +%FT%TZ) done $out"
done; done
