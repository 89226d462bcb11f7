#!/usr/bin/env bash
# Benchmark of `grasp-ml eval` on a grid of the thesis's size (issue 6,
# docs/eval.md): 11 data sets (five of 4,446-8,990 samples, six of 50-148),
# x 7 feature representations x 4 classifiers, ten-fold cross-validation.
#
#   scripts/bench/eval_grid.sh [SCALE [THREADS]]
#
# SCALE multiplies the five large data sets (1 = thesis size; 0.1 runs in a
# few minutes). Needs a Release build (GRASPML_BIN, default build/...).
# EVAL_FEATURES, EVAL_CLASSIFIERS (default all) and EVAL_ARGS pass options on.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
scale="${1:-1}"
threads="${2:-0}"
gm="${GRASPML_BIN:-$root/build/apps/grasp-ml/grasp-ml}"
work="${GRASPML_BENCH_OUT:-$root/out/bench-eval-$scale}"
export GRASPML_CONFIG_DIR="${GRASPML_CONFIG_DIR:-$root/configs}"
mkdir -p "$work"
echo "== machine"; (lscpu | grep -E "Model name|^CPU\(s\)" ; nproc) || true
echo "== data (scale $scale) -> $work"
/usr/bin/python3 "$root/scripts/bench/make_eval_grid_data.py" "$work" "$scale" >/dev/null
data=()
for d in D1 D2 D3 D4 D5 D6 D7 D8 D9 D10 D11; do
  hand=sdh; case $d in D9|D10|D11) hand=wrt102;; esac
  [ -f "$work/$d.h5" ] || "$gm" ingest "$work/$d.jsonl" --hand "$hand" -o "$work/$d.h5"
  data+=("$work/$d.h5")
done
rm -rf "$work/eval"
echo "== eval: ${#data[@]} data sets x all features x all classifiers, 10-fold"
# The machine is shared: the load average at start and end and the CPU time
# (user + sys of all threads) go with the wall time.
echo "== load at start: $(cut -d' ' -f1-3 /proc/loadavg)"
start=$(date +%s.%N)
/usr/bin/time -f "== cpu time: %U s user + %S s sys, max RSS %M KB" \
  "$gm" eval --data "${data[@]}" --features "${EVAL_FEATURES:-all}" --classifiers "${EVAL_CLASSIFIERS:-all}" --threads "$threads" -o "$work/eval" -q ${EVAL_ARGS:-}
end=$(date +%s.%N)
echo "== load at end: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== wall time: $(echo "$end - $start" | bc) s"
echo "== matrix: $work/eval/matrix.md"
