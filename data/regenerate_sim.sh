#!/bin/sh
# Regenerates the bundled simulated data set data/sim_pjg.h5 and data/sim_3f.h5
# (MuJoCo 2.2.2, grasp-ml record; docs/record.md). Deterministic: the same
# commands give the same grasps (contents) on every machine; --created fixes
# the provenance time. Usage: data/regenerate_sim.sh [path/to/grasp-ml]
set -eu
GM=${1:-grasp-ml}
cd "$(dirname "$0")"
rm -f sim_pjg.h5 sim_3f.h5
R="$GM record -q --created=2026-12-12T00:00:00Z"
# Parallel-jaw gripper (WRT-102-like): 160 grasps
$R --hand sim:pjg --object cylinder     --strategy side      --n 60 --seed 7  -o sim_pjg.h5
$R --hand sim:pjg --object box          --strategy top       --n 40 --seed 8  -o sim_pjg.h5 --append
$R --hand sim:pjg --object bottle       --strategy side      --n 30 --seed 9  -o sim_pjg.h5 --append
$R --hand sim:pjg --object sauce_bottle --strategy spherical --n 30 --seed 10 -o sim_pjg.h5 --append --scale 0.75
# Three-finger hand (SDH-like, distal sensors): 90 grasps
$R --hand sim:3f  --object cylinder     --strategy side      --n 50 --seed 11 -o sim_3f.h5
$R --hand sim:3f  --object bottle       --strategy side      --n 25 --seed 12 -o sim_3f.h5 --append --scale 1.25
$R --hand sim:3f  --object bottle       --strategy spherical --n 15 --seed 13 -o sim_3f.h5 --append
