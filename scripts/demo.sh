#!/usr/bin/env bash
# The main job on bundled data: set up (apt-get), build Release, then
#   ingest a bundled example recording -> grasps.h5, and describe it (info).
# Later stages (record -> extract -> ten-fold evaluation table) are appended
# here as they land.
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

echo "== ingest: bundled JSON Lines example (WRT-102 parallel jaw) -> $out/example.h5"
"$gm" ingest "$root/data/example_wrt102.jsonl" --hand wrt102 -o "$out/example.h5"
echo "== info"
"$gm" info "$out/example.h5"
