#!/usr/bin/python3
"""Writes data/example_wrt102.jsonl, the small bundled example recording used by
scripts/demo.sh and the ingest tests: 40 grasps of a WRT-102-like parallel jaw
(two 14x6 pads, 12-bit readings, opening width in mm), one JSON sequence per
line. The contact patch grows while the jaws close; grasps with a high final
force near the pad centre are labelled stable. Synthetic: it exercises the
format, it is not physics (the simulated hands of `grasp-ml record` are).

    /usr/bin/python3 scripts/make_example_data.py data/example_wrt102.jsonl
"""
import json
import math
import random
import sys

rnd = random.Random(20121012)
out = open(sys.argv[1] if len(sys.argv) > 1 else "data/example_wrt102.jsonl", "w")
for g in range(40):
    T = rnd.randint(20, 40)
    force = rnd.uniform(0.2, 1.0)          # fraction of full scale at the end
    offset = rnd.uniform(-4.0, 4.0)        # contact centre offset in rows
    width = rnd.uniform(40, 80)            # object width in mm
    stable = force > 0.45 and abs(offset) < 3.0
    samples = []
    for t in range(T):
        close = t / (T - 1)
        contact = max(0.0, (close - 0.4) / 0.6)
        pads = {}
        for side in ("left", "right"):
            cr = 6.5 + offset + (0.3 if side == "right" else -0.3)
            img = []
            for r in range(14):
                for c in range(6):
                    d2 = (r - cr) ** 2 / 6.0 + (c - 2.5) ** 2 / 2.0
                    v = 4095 * force * contact * math.exp(-d2) + rnd.gauss(0, 6)
                    img.append(int(min(4095, max(0, round(v)))))
            pads[side] = img
        opening = width + (1 - close) * 30 - contact * force * 2.0
        samples.append({"time": round(t * 0.01, 2), "tactile": pads, "joints": [round(opening, 3)]})
    obj = rnd.choice(["box", "cylinder"])
    out.write(json.dumps({"id": f"ex{g:03d}", "label": "stable" if stable else "unstable", "object": obj,
                          "object_class": obj, "strategy": rnd.choice(["side", "top"]),
                          "extra": {"final_force_fraction": round(force, 3)}, "samples": samples},
                         separators=(",", ":")) + "\n")
out.close()
