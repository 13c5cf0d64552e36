#!/usr/bin/env bash
# Interrupts a run with SIGINT once its file exists, then resumes it: the run must stop with
# exit 130 and the resume finish with 0, so that the signal, close and resume paths run under
# the sanitizers. Usage: interrupt_and_resume.sh RAFTBOX RUN.ini OUT.h5
set -euo pipefail
raftbox=$1 ini=$2 out=$3
rm -f "$out"
# About 2 s of simulation under the sanitizers; the signal goes as soon as the file exists.
"$raftbox" "$ini" --set system.radius=50 --set run.frames=100 --set run.frame_spacing=linear --threads 2 --quiet \
	-o "$out" &
pid=$!
for _ in $(seq 1 600); do
	[ -e "$out" ] && break
	sleep 0.01
done
kill -INT "$pid"
status=0
wait "$pid" || status=$?
if [ "$status" != 130 ]; then
	echo "interrupt_and_resume: expected exit 130 after SIGINT, got $status" >&2
	exit 1
fi
"$raftbox" --resume "$out" --threads 1 --quiet
echo "interrupt_and_resume: interrupted (130) and resumed (0): $out"
