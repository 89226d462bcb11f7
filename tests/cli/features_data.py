"""Small grasps.h5 inputs for the extract/show CLI tests: a 2-sensor test hand,
JSON Lines sequences from a seeded numpy generator, ingested with the real
binary. Joint j0 is made informative of the label so that the per-feature
rate has a feature to find."""
import json
import os

import numpy as np

from clitest import run

HAND = {
    "name": "cli2",
    "description": "two small pads for the features CLI tests",
    "sensors": [
        {"name": "left", "rows": 5, "cols": 4, "full_scale": 100, "unit": "raw", "view": [0, 0]},
        {"name": "right", "rows": 4, "cols": 3, "full_scale": 100, "unit": "raw", "view": [0, 1]},
    ],
    "joints": [{"name": "j0", "unit": "rad"}, {"name": "j1", "unit": "rad"}],
}


def hand_variant(**changes):
    h = json.loads(json.dumps(HAND))
    for k, v in changes.items():
        h[k] = v
    return h


def make_sequences(hand, n=30, T=4, seed=1):
    rng = np.random.default_rng(seed)
    seqs = []
    for i in range(n):
        label = i % 2
        samples = []
        for t in range(T):
            tactile = {}
            for s in hand["sensors"]:
                v = rng.integers(0, 101, size=(s["rows"], s["cols"])).astype(float)
                v[rng.random(v.shape) < 0.3] = 0
                tactile[s["name"]] = v.tolist()
            joints = [float(label + 0.1 * rng.random()), float(rng.random())][:len(hand["joints"])]
            samples.append({"time": 0.01 * t, "tactile": tactile, "joints": joints})
        seqs.append({"id": f"g{i:02d}", "label": "stable" if label else "unstable",
                     "object": ["cup", "box", "can"][i % 3], "object_class": "cls", "strategy": "side",
                     "samples": samples})
    return seqs


def write_grasps(test, name="grasps.h5", hand=None, n=30, T=4, seed=1):
    """Writes the hand spec and JSON Lines, ingests them; returns (h5 path, sequences)."""
    hand = hand or HAND
    hp = test.write(name + ".hand.json", json.dumps(hand))
    seqs = make_sequences(hand, n=n, T=T, seed=seed)
    jp = test.write(name + ".jsonl", "".join(json.dumps(s) + "\n" for s in seqs))
    out = test.path(name)
    run("ingest", jp, "--hand", hp, "-o", out, "-q", check=0)
    return out, seqs


def frames(seq, t):
    """{sensor: ndarray} of sample t of a sequence from make_sequences."""
    return {k: np.array(v, dtype=float) for k, v in seq["samples"][t]["tactile"].items()}
