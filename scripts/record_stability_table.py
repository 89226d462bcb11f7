#!/usr/bin/python3
"""What drives stability in simulated recordings: stable rate per quantile
bin of grip force, mass, friction, pose offset and approach, from the extra
JSON that `grasp-ml record` stores with every simulated grasp.

    scripts/record_stability_table.py data/*.h5 > table.md
    scripts/record_stability_table.py --by-object FILE.h5 ...   # + per object and scale

The first table is issue #3's label-balance check: on each hand and
strategy both labels should occur in at least 25 % of the grasps.
"""
import json
import sys

import h5py
import numpy as np


def load(paths):
    rows = []
    for p in paths:
        with h5py.File(p, "r") as f:
            n = int(f.attrs["sequence_count"])
            hand = json.loads(f.attrs["hand_spec"])["name"]
            for i in range(n):
                e = json.loads(f["sequences/extra"][i])
                s = f["sequences/strategy"][i]
                s = s.decode() if isinstance(s, bytes) else s
                st = e.get("strategy", {})
                off = st.get("offset", [0, 0, 0])
                ang = abs(st.get("yaw_deg", 0) if isinstance(st.get("yaw_deg", 0), (int, float)) else 0)
                ang = max(ang, abs(st.get("tilt_deg", 0)) if isinstance(st.get("tilt_deg", 0), (int, float)) else 0)
                if "elevation_deg" in st:
                    ang = st["elevation_deg"]
                o = f["sequences/object"][i]
                o = o.decode() if isinstance(o, bytes) else o
                rows.append({"hand": hand, "strategy": s, "object": o, "scale": e.get("scale", 1.0),
                             "label": int(f["sequences/label"][i]),
                             "force": e["force"], "mass": e["mass"], "friction": e["friction"],
                             "slip ratio F/(mg/2mu)": e["force"] / (e["mass"] * 9.81 / (2 * e["friction"])),
                             "offset mm": 1000 * float(np.linalg.norm(off)), "approach angle deg": ang,
                             "unsensed contact": float(e.get("unsensed_contact", False))})
    return rows


def main():
    args = sys.argv[1:]
    by_object = "--by-object" in args
    rows = load([a for a in args if a != "--by-object"])

    def balance_table(keys, names):
        print("| " + " | ".join(names) + " | grasps | stable / unstable | stable | both ≥ 25 % |")
        print("|" + "---|" * (len(names) + 4))
        for g in sorted({tuple(r[k] for k in keys) for r in rows}, key=str):
            sel = [r for r in rows if tuple(r[k] for k in keys) == g]
            st = sum(r["label"] == 1 for r in sel)
            un = sum(r["label"] == 0 for r in sel)
            rate = st / len(sel)
            ok = "yes" if min(st, un) >= 0.25 * len(sel) else "**no**"
            print("| " + " | ".join(str(v) for v in g) + f" | {len(sel)} | {st} / {un} | {100 * rate:.0f}% | {ok} |")
        print()

    balance_table(["hand", "strategy"], ["hand", "strategy"])
    if by_object:
        balance_table(["hand", "strategy", "object", "scale"], ["hand", "strategy", "object", "scale"])
    print("Stable rate per quartile of each parameter (all grasps above):")
    print()
    keys = ["force", "mass", "friction", "slip ratio F/(mg/2mu)", "offset mm", "approach angle deg", "unsensed contact"]
    print("| parameter | Q1 | Q2 | Q3 | Q4 |")
    print("|---|---|---|---|---|")
    lab = np.array([r["label"] == 1 for r in rows])
    for k in keys:
        v = np.array([r[k] for r in rows])
        if k == "unsensed contact":
            cells = [f"no: {100 * lab[v == 0].mean():.0f}% (n={int((v == 0).sum())})" if (v == 0).any() else "-",
                     f"yes: {100 * lab[v == 1].mean():.0f}% (n={int((v == 1).sum())})" if (v == 1).any() else "-", "", ""]
        else:
            q = np.quantile(v, [0, 0.25, 0.5, 0.75, 1])
            cells = []
            for b in range(4):
                m = (v >= q[b]) & ((v <= q[b + 1]) if b == 3 else (v < q[b + 1]))
                cells.append(f"{q[b]:.3g}–{q[b + 1]:.3g}: {100 * lab[m].mean():.0f}%" if m.any() else "-")
        print(f"| {k} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
