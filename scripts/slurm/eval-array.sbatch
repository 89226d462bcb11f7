#!/bin/bash
# grasp-ml eval as a Slurm job array: task K of N runs `eval --shard K/N`
# (a deterministic round robin of the grid's cells) into OUTDIR/shard-K-of-N.json;
# the cell cache in OUTDIR/cache lets a failed or pre-empted task resume.
# When every task has finished, merge (gives the same tables, byte for byte,
# as one unsharded run):
#
#   jid=$(sbatch --parsable --array=1-16 scripts/slurm/eval-array.sbatch out/ D1.h5 D2.h5 ... D11.h5)
#   sbatch --dependency=afterok:$jid scripts/slurm/eval-array.sbatch --merge out/ 16
#
# Environment: GRASPML_BIN (default: grasp-ml on PATH), EVAL_FEATURES (all),
# EVAL_CLASSIFIERS (all), EVAL_ARGS (extra options, e.g. "--protocol loo --group object").
#SBATCH --job-name=grasp-ml-eval
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=grasp-ml-eval-%A_%a.log
set -euo pipefail
gm="${GRASPML_BIN:-grasp-ml}"

if [ "${1:-}" = "--merge" ]; then
  out="$2"; n="$3"
  shards=()
  for k in $(seq 1 "$n"); do shards+=("$out/shard-$k-of-$n.json"); done
  exec "$gm" eval merge "${shards[@]}" -o "$out/final"
fi

out="$1"; shift
: "${SLURM_ARRAY_TASK_ID:?run this script with sbatch --array=1-N}"
min="${SLURM_ARRAY_TASK_MIN:-1}"
max="${SLURM_ARRAY_TASK_MAX:-$SLURM_ARRAY_TASK_ID}"
k=$((SLURM_ARRAY_TASK_ID - min + 1))
n=$((max - min + 1))
# shellcheck disable=SC2086  # EVAL_ARGS is a list of options on purpose
exec "$gm" eval --data "$@" --features "${EVAL_FEATURES:-all}" --classifiers "${EVAL_CLASSIFIERS:-all}" \
  --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-0}" -o "$out" ${EVAL_ARGS:-}
