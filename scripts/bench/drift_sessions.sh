#!/usr/bin/env bash
# Cross-session drift experiment (issue #14; thesis 4.5.4, Table 4.16) on
# simulated sessions: session s1 as recorded, session s2 with a weaker, offset
# sensor that keeps drifting while it records. Writes everything into OUT and
# prints the tables recorded in docs/drift.md.
#   scripts/bench/drift_sessions.sh [OUT=drift-bench] [N=150 grasps per session]
set -euo pipefail
OUT=${1:-drift-bench}
N=${2:-150}
BIN=${GRASPML_BIN:-$(dirname "$0")/../../build/apps/grasp-ml/grasp-ml}
THREADS=${THREADS:-2}
mkdir -p "$OUT"
G=$OUT/grasps.h5
if [ ! -f "$G" ]; then
  # s1: nominal sensor. s2: 40 % less sensitive, +60 counts zero offset on
  # every taxel, and 20 % further sensitivity loss per 1000 grasps (--drift).
  "$BIN" record --hand sim:pjg --object cylinder --strategy side --n "$N" --seed 1 --session s1 \
    --threads "$THREADS" -q -o "$G.tmp"
  "$BIN" record --hand sim:pjg --object cylinder --strategy side --n "$N" --seed 2 --session s2 \
    --set sensor.session_gain=0.6 --set sensor.session_offset=60 --drift -0.2 \
    --threads "$THREADS" -q --append -o "$G.tmp"
  mv "$G.tmp" "$G"
fi
"$BIN" info "$G" | grep -E "sequences|labels|sessions"

echo "== drift measurement"
"$BIN" drift "$G" --sessions s1,s2 -o "$OUT/drift" -q
"$BIN" drift "$G" --sessions s1,s2 | sed -n '5,11p'

COMMON=(-f moments -c svm,adaboost --threads "$THREADS" --no-cache)
echo "== same-session reference: 10-fold cross-validation within s2 (no compensation)"
"$BIN" eval "$G" --where session=s2 --names same-s2 "${COMMON[@]}" -o "$OUT/same"
echo "== cross-session: train s1, test s2, with and without each compensation"
"$BIN" eval "$G" --train-sessions s1 --test-sessions s2 \
  --compensate none,baseline,robust,baseline+robust,session,baseline+session \
  --names cross "${COMMON[@]}" -o "$OUT/cross"

echo "== Table 4.16 style: continuous filters, train s1, test s2"
# Table 4.16: the SVM of thesis 4.5.4 on moments + joint angles, every sample
# classified and filtered; uncompensated and with each compensation.
for C in none baseline+robust session; do
  case $C in
    none) COMP='{}' ;;
    baseline+robust) COMP='{"baseline": true, "normalise": "hand"}' ;;
    session) COMP='{"session_standardize": true}' ;;
  esac
  echo "{\"representations\": [\"moments\"], \"joints\": true, \"compensation\": $COMP}" > "$OUT/spec_$C.json"
  echo "-- compensation: $C"
  "$BIN" eval --continuous "$G" --train-sessions s1 --test-sessions s2 -f "$OUT/spec_$C.json" --threads "$THREADS" \
    -o "$OUT/continuous_$C" | grep -E "^\| (Stable|Unstable)|Table 4.1[1-4]"
done
