#!/usr/bin/env python3
"""Example driver for grasp-ml's JSON-Lines bridge (docs/bridge-protocol.md).

Writes synthetic grasps for the sim_pjg hand spec (two 14x6 pads, one
opening joint) to stdout, or to a TCP port where `grasp-ml record` listens:

    scripts/bridge_example.py | grasp-ml record --hand jsonl:- --bridge-hand sim_pjg -o real.h5
    grasp-ml record --hand jsonl:tcp://127.0.0.1:5555 --bridge-hand sim_pjg -o real.h5 &
    scripts/bridge_example.py --tcp 127.0.0.1:5555

Replace `read_hand()` with your hand's SDK or ROS subscriber. Grasps sent
with "label": null are labelled by the operator on grasp-ml's terminal.
"""
import argparse
import json
import math
import socket
import sys

ROWS, COLS = 14, 6


def read_hand(t, width):
    """One reading: a pressure blob that grows as the jaw closes (stand-in for a real SDK call)."""
    load = max(0.0, (0.06 - width) * 4e4)
    pad = [[round(load * math.exp(-((r - 6.5) ** 2 + (c - 2.5) ** 2) / 8.0), 1) for c in range(COLS)]
           for r in range(ROWS)]
    return {"left": pad, "right": pad}, [width]


def grasps(n, unlabelled):
    for g in range(n):
        yield {"type": "begin", "id": f"example-{g}", "object": "cup", "object_class": "cylinder",
               "strategy": "side", "pose": None, "extra": {"operator": "example"}}
        for k in range(50):  # 0.5 s at 100 Hz
            t = k / 100.0
            tactile, joints = read_hand(t, 0.08 - 0.0005 * k)
            yield {"type": "sample", "t": t, "tactile": tactile, "joints": joints}
        yield {"type": "end", "label": None if unlabelled else ("stable" if g % 2 == 0 else "unstable")}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=3, help="number of grasps")
    ap.add_argument("--tcp", help="HOST:PORT where grasp-ml record listens (default: stdout)")
    ap.add_argument("--unlabelled", action="store_true", help="let the operator label each grasp")
    a = ap.parse_args()
    if a.tcp:
        host, port = a.tcp.rsplit(":", 1)
        sock = socket.create_connection((host, int(port)))
        out = sock.makefile("w")
    else:
        out = sys.stdout
    for msg in grasps(a.n, a.unlabelled):
        out.write(json.dumps(msg) + "\n")
    out.flush()


if __name__ == "__main__":
    main()
