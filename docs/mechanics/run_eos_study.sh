#!/bin/bash
# EOS study: params/eos.ini (R_sys 30 d, default steps), attraction 1 and 0, wall speeds 3e-3
# and 1e-3 d/tau, seeds 1 and 2, one run relaxed 10 tau first; two at a time, nice 10.
# Usage: docs/mechanics/run_eos_study.sh FOLDER (from the checkout root; RAFTBOX: the binary).
B=$(realpath "${RAFTBOX:-./raftbox}")
P=$(realpath params/eos.ini)
mkdir -p "$1" && cd "$1"
job() { # name sets...
  n=$1; shift
  [ -f $n.h5 ] && return
  nice -n 10 $B "$P" --set run.frames=300 "$@" --threads 1 --quiet -o $n.part.h5 && mv $n.part.h5 $n.h5
  echo "$(date -u +%FT%TZ) done $n"
}
list=(
 "A1_v3e-3_s1 --set eos.wall_speed=0.003 --set system.seed=1"
 "A0_v3e-3_s1 --set eos.wall_speed=0.003 --set system.seed=1 --set forces.attraction=0"
 "A1_v1e-3_s1 --set eos.wall_speed=0.001 --set system.seed=1"
 "A0_v1e-3_s1 --set eos.wall_speed=0.001 --set system.seed=1 --set forces.attraction=0"
 "A1_v3e-3_s2 --set eos.wall_speed=0.003 --set system.seed=2"
 "A0_v3e-3_s2 --set eos.wall_speed=0.003 --set system.seed=2 --set forces.attraction=0"
 "A1r10_v3e-3_s1 --set eos.wall_speed=0.003 --set system.seed=1 --set system.relax_time=10"
 "A1_v1e-3_s2 --set eos.wall_speed=0.001 --set system.seed=2"
 "A0_v1e-3_s2 --set eos.wall_speed=0.001 --set system.seed=2 --set forces.attraction=0"
)
i=0
for item in "${list[@]}"; do
  job $item &
  i=$((i+1)); if [ $((i % 2)) -eq 0 ]; then wait; fi
done
wait
echo "$(date -u +%FT%TZ) all done"
