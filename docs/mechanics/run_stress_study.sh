#!/bin/bash
# Stress study: default.ini at R_sys 100 d, phi_init 0.3, run.stress, dgamma x seed.
B=/tmp/s34/study/raftbox-2b69f76cb5a9
for dg in 3 24 1.5 12 6 18; do for s in 1 2; do
  out=dg${dg}_s${s}.h5
  [ -f $out ] && continue
  nice -n 10 $B /work/wt34/params/default.ini --set system.radius=100 --set surfactant.dgamma=$dg --set system.seed=$s \
    --set run.stress=true --set run.frames=120 --threads 1 --quiet -o $out.tmp.h5 && mv $out.tmp.h5 $out
  echo "$(date -u +%FT%TZ) done $out"
done; done
