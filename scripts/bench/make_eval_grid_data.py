#!/usr/bin/python3
"""Synthetic data sets of the thesis's sizes for the eval benchmark (Table 4.3:
balanced sample sizes 6400, 4906, 4446, 5302, 8990 for the simulated SDH sets
D1-D5, 140, 100, 50 for the real SDH sets D6-D8 and 148, 148, 100 for the
WRT-102 sets D9-D11). One JSON Lines file per data set, one sample per grasp
(the final sample x_T is what the performance experiments classify), half
stable, half unstable. Stable grasps press harder and nearer the pad centres;
the class overlap is tuned so that rates land in the thesis's 55-90 % range.
Synthetic: it has the shape and size of the thesis data, not its physics.

    /usr/bin/python3 scripts/bench/make_eval_grid_data.py OUTDIR [SCALE]

SCALE (default 1) multiplies the five large sizes (e.g. 0.1 for a quick run).
"""
import json
import math
import os
import random
import sys

out = sys.argv[1]
scale = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
os.makedirs(out, exist_ok=True)
SDH = [("f1_proximal", 14, 6), ("f1_distal", 13, 6), ("thumb_proximal", 14, 6), ("thumb_distal", 13, 6),
       ("f3_proximal", 14, 6), ("f3_distal", 13, 6)]
WRT = [("left", 14, 6), ("right", 14, 6)]
SETS = [("D1", 6400, "sdh", 1.0), ("D2", 4906, "sdh", 0.35), ("D3", 4446, "sdh", 0.4), ("D4", 5302, "sdh", 0.9),
        ("D5", 8990, "sdh", 0.6), ("D6", 140, "sdh", 1.6), ("D7", 100, "sdh", 1.5), ("D8", 50, "sdh", 1.1),
        ("D9", 148, "wrt102", 0.8), ("D10", 148, "wrt102", 0.2), ("D11", 100, "wrt102", 0.4)]


def pad(rnd, rows, cols, force, cr, cc, spread):
    img = []
    for r in range(rows):
        for c in range(cols):
            d2 = (r - cr) ** 2 / spread + (c - cc) ** 2 / (spread / 3)
            v = 4095 * force * math.exp(-d2) + rnd.gauss(0, 40)
            img.append(int(min(4095, max(0, round(v)))))
    return img


for si, (name, n, hand, sep) in enumerate(SETS):
    if n > 1000:
        n = max(20, int(round(n * scale / 2)) * 2)
    rnd = random.Random(1000 + si)
    sensors = SDH if hand == "sdh" else WRT
    path = os.path.join(out, f"{name}.jsonl")
    with open(path, "w") as f:
        for g in range(n):
            stable = g % 2 == 0
            s = (1 if stable else -1) * sep
            tactile = {}
            for (sn, rows, cols) in sensors:
                force = min(1.0, max(0.02, 0.45 + 0.12 * s + rnd.gauss(0, 0.2)))
                cr = rows / 2 + rnd.gauss(0, 2.5 - 0.4 * s)
                cc = cols / 2 - 0.5 + rnd.gauss(0, 1.0)
                spread = max(1.0, 6 + 1.5 * s + rnd.gauss(0, 2))
                contact = "proximal" not in sn or rnd.random() < 0.4 + 0.1 * s
                tactile[sn] = pad(rnd, rows, cols, force if contact else 0.0, cr, cc, spread)
            if hand == "sdh":
                joints = [round(rnd.gauss(0.3 + 0.05 * s, 0.2), 4) for _ in range(7)]
            else:
                joints = [round(rnd.uniform(40, 80) - 2 * s, 3)]
            obj = ["cylinder", "bottle", "box"][g % 3]
            f.write(json.dumps({"id": f"{name}-{g:05d}", "label": "stable" if stable else "unstable", "object": obj,
                                "object_class": obj, "strategy": "side",
                                "samples": [{"time": 0.0, "tactile": tactile, "joints": joints}]},
                               separators=(",", ":")) + "\n")
    print(name, n, hand, path)
