#!/usr/bin/env bash
# The main job on bundled data: set up (apt-get), build Release, then
#   1. ingest a bundled recording (JSON Lines) -> grasps.h5, and describe it;
#   2. record a few grasps live with the simulated parallel-jaw gripper (MuJoCo);
#   3. extract features and show a tactile image;
#   4. ten-fold cross-validation of every feature representation x classifier
#      on the bundled simulated data sets, printed as a Table 4.4-style matrix.
# Outputs go to out/demo/ (GRASPML_DEMO_OUT to change).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/setup.sh"
root="$(graspml_root)"
graspml_install_packages
graspml_build "$root/build"
gm="$root/build/apps/grasp-ml/grasp-ml"
export GRASPML_CONFIG_DIR="$root/configs"
out="${GRASPML_DEMO_OUT:-$root/out/demo}"
mkdir -p "$out"

echo "== 1. ingest: bundled JSON Lines example (WRT-102 parallel jaw) -> $out/example.h5"
"$gm" ingest "$root/data/example_wrt102.jsonl" --hand wrt102 -o "$out/example.h5"
"$gm" info "$out/example.h5"

echo
echo "== 2. record: 12 simulated grasps, parallel jaw, cylinder, side approach (MuJoCo)"
rm -f "$out/recorded.h5"
"$gm" record --hand sim:pjg --object cylinder --strategy side --n 12 --seed 7 -o "$out/recorded.h5"

echo
echo "== 3. extract moments + joints, and render the last sample of the first grasp"
"$gm" extract "$root/data/sim_pjg.h5" --features moments -o "$out/pjg_moments.h5"
"$gm" info "$out/pjg_moments.h5" > "$out/pjg_moments.info.txt"
echo "features.h5 described in $out/pjg_moments.info.txt"
first=$(/usr/bin/python3 -c 'import h5py,sys; print(h5py.File(sys.argv[1], "r")["sequences/id"][0].decode())' "$root/data/sim_pjg.h5")
"$gm" show "$root/data/sim_pjg.h5" --sequence "$first" --time last -o "$out/tactile.png"
echo "tactile image: $out/tactile.png"

echo
echo "== 4. eval: ten-fold CV, 7 representations x 4 classifiers, bundled sim data (Table 4.4 layout)"
"$gm" eval --data "$root/data/sim_pjg.h5" "$root/data/sim_3f.h5" --features all --classifiers all \
  --seed 1 -o "$out/eval"
echo "tables: $out/eval/matrix.md, $out/eval/summary.md, $out/eval/confusion.md"
