#!/bin/sh
# Simulated grasps per second for each hand, on 1 thread and on all cores.
# Usage: scripts/bench/record_bench.sh [path/to/grasp-ml] [grasps per run]
set -eu
GM=${1:-grasp-ml}
N=${2:-20}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
for hand in pjg 3f; do
  for threads in 1 0; do
    $GM record --hand sim:$hand --object cylinder --strategy side --n "$N" --seed 1 --threads $threads \
      -o "$T/$hand-$threads.h5" --json -q > "$T/s.json"
    /usr/bin/python3 -c "
import json; s = json.load(open('$T/s.json'))
print(f\"sim:$hand threads=${threads:-all} grasps={s['recorded']} seconds={s['seconds']:.1f} grasps/s={s['recorded'] / s['seconds']:.2f}\")"
  done
done
