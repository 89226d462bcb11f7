#!/usr/bin/python3
"""Simulated grasps: CPU seconds per grasp for each hand and object (side
grasps, default parameters, one thread, so the figure is one core's
capacity; it includes the process start-up, ≈ 0.25 s, so use --n 40 or
more), and optionally one whole data set recorded on all cores, timed by
the wall clock (issue 3's goal: 5,000 parallel-jaw grasps in under 10 min
on 2 cores).

usage: /usr/bin/python3 scripts/bench/record_bench.py GRASP_ML [--n 40] [--seed 21]
           [--hands pjg,3f] [--objects box,cylinder,...] [--whole 5000]

--whole N records the issue's own example, `record --hand sim:pjg --object
cylinder --strategy side --seed 7`, with --n N on all cores and reports its
wall time.
"""
import argparse
import json
import os
import resource
import subprocess
import tempfile
import time


def record(gm, out, hand, obj, n, seed, threads):
    """Runs one recording; returns (summary, CPU seconds of the child, wall seconds)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    res = subprocess.run([gm, "record", "--hand", "sim:" + hand, "--object", obj, "--strategy", "side", "--n", str(n),
                          "--seed", str(seed), "--threads", str(threads), "-o", out, "--json", "-q"],
                         check=True, capture_output=True, text=True)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads(res.stdout), cpu, wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("grasp_ml")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--seed", type=int, default=21)
    ap.add_argument("--hands", default="pjg,3f")
    ap.add_argument("--objects", default="box,cylinder,sphere,bottle,sauce_bottle")
    ap.add_argument("--whole", type=int, default=0)
    a = ap.parse_args()
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        print(f"| hand | object (side) | grasps | stable | CPU s / grasp | grasps / s per core "
              f"| 5,000 on {cores} cores (min) |")
        print("|---|---|---|---|---|---|---|")
        for hand in a.hands.split(","):
            for obj in a.objects.split(","):
                out = os.path.join(tmp, f"{hand}-{obj}.h5")
                s, cpu, _ = record(a.grasp_ml, out, hand, obj, a.n, a.seed, 1)
                os.remove(out)
                per = cpu / s["recorded"]
                print(f"| sim:{hand} | {obj} | {s['recorded']} | {s['labels']['stable']} | {per:.3f} | {1 / per:.1f} "
                      f"| {5000 * per / cores / 60:.1f} |", flush=True)
        if a.whole:
            out = os.path.join(tmp, "whole.h5")
            s, cpu, wall = record(a.grasp_ml, out, "pjg", "cylinder", a.whole, 7, 0)
            print(f"\nwhole: sim:pjg cylinder side --n {a.whole} --seed 7 on {cores} cores: {s['recorded']} grasps "
                  f"({s['labels']['stable']} stable) in {wall:.0f} s wall = {wall / 60:.1f} min ({cpu:.0f} CPU-s, "
                  f"{cpu / s['recorded']:.3f} per grasp)")


if __name__ == "__main__":
    main()
