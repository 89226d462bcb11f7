#!/usr/bin/env bash
# Regenerates the binary seed corpora of the fuzz targets from the small text
# seeds, with the grasp-ml binary given as $1 (default build/apps/grasp-ml/grasp-ml).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
gm="${1:-$here/../../build/apps/grasp-ml/grasp-ml}"
export GRASPML_CONFIG_DIR="$here/../../configs" SOURCE_DATE_EPOCH=1355314500
c="$here/corpus"
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/hand.json" <<'JSON'
{"name":"fuzz","sensors":[{"name":"left","rows":3,"cols":3,"full_scale":4095},{"name":"right","rows":3,"cols":3,"full_scale":4095}],"joints":[{"name":"opening","unit":"mm"}]}
JSON
/usr/bin/python3 - "$tmp/g.jsonl" <<'PY'
import json, random, sys
r = random.Random(5)
with open(sys.argv[1], "w") as f:
    for i in range(24):
        s = []
        for t in range(3):
            s.append({"time": t * 0.1, "tactile": {"left": [r.randint(0, 4095) for _ in range(9)],
                      "right": [r.randint(0, 4095) for _ in range(9)]}, "joints": [50 - t - (i % 2) * 5]})
        f.write(json.dumps({"id": f"g{i}", "label": "stable" if i % 2 else "unstable", "object": "box", "samples": s}) + "\n")
PY
"$gm" ingest "$tmp/g.jsonl" --hand "$tmp/hand.json" -o "$tmp/g.h5" -q
mkdir -p "$c/fuzz_features_table_h5" "$c/fuzz_learn_model_bundle" "$c/fuzz_gp_object_model"
"$gm" extract "$tmp/g.h5" --features moments -o "$c/fuzz_features_table_h5/moments.h5"
"$gm" train "$c/fuzz_features_table_h5/moments.h5" -c knn -o "$c/fuzz_learn_model_bundle/knn.gmb"
"$gm" train "$c/fuzz_features_table_h5/moments.h5" -c svm -o "$c/fuzz_learn_model_bundle/svm.gmb"
/usr/bin/python3 - "$tmp/grid.csv" <<'PY'
import math, sys
with open(sys.argv[1], "w") as f:
    f.write("x,z,theta,joint0,stability\n")
    for i in range(6):
        for k in range(5):
            x, th = -0.05 + 0.02 * i, -math.pi + 1.2 * k
            f.write(f"{x},{0.01 * k},{th},{math.tanh(20 * x) + 0.1 * math.sin(th)},{max(0, 0.3 - abs(x) * 4)}\n")
PY
"$gm" gp fit --data "$tmp/grid.csv" --inputs x,z,theta --outputs joint0,stability --inference exact -o "$c/fuzz_gp_object_model/tiny.gpm"
ls -la "$c"/fuzz_features_table_h5 "$c"/fuzz_learn_model_bundle "$c"/fuzz_gp_object_model
