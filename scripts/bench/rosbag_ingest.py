#!/usr/bin/python3
"""Benchmark of `grasp-ml ingest` on a ROS bag (docs/rosbag.md) against
Debian's python3-rosbag reading the same bag.

  /usr/bin/python3 scripts/bench/rosbag_ingest.py [MINUTES=10] [COMPRESSION=bz2]

Writes an SDH session of MINUTES minutes (schunk_sdh/TactileSensor at 30 Hz,
/joint_states at 50 Hz, a grasp every 4 s, as tests/fixtures/data/rosbag/
make_rosbag_fixtures.py does for sdh.bag) into out/bench-rosbag/, then times
grasp-ml ingest (decode + align + write grasps.h5) and rosbag's
read_messages over the two topics (decode only, genpy classes)."""
import importlib.util
import os
import random
import subprocess
import sys
import time

import genpy
import rosbag
from sensor_msgs.msg import JointState

root = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
spec = importlib.util.spec_from_file_location(
    "fx", os.path.join(root, "tests", "fixtures", "data", "rosbag", "make_rosbag_fixtures.py"))
fx = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fx)
minutes = float(sys.argv[1]) if len(sys.argv) > 1 else 10
comp = sys.argv[2] if len(sys.argv) > 2 else "bz2"
gm = os.environ.get("GRASPML_BIN", os.path.join(root, "build", "apps", "grasp-ml", "grasp-ml"))
out = os.path.join(root, "out", "bench-rosbag")
os.makedirs(out, exist_ok=True)
bag_path = os.path.join(out, f"sdh_{minutes:g}min_{comp}.bag")
if not os.path.exists(bag_path):
    rnd = random.Random(1)
    vals = {s: fx.blob(rnd, rows, 6, 3000) for s, rows in fx.SDH_SENSORS}
    with rosbag.Bag(bag_path + ".tmp", "w", compression=comp) as b:
        n = int(minutes * 60 * 30)
        for k in range(n):
            ns = fx.T0 + k * 33_333_333 + (k // 90) * 1_000_000_000  # 3 s grasp, 1 s pause
            m = fx.TACTILE_SENSOR()
            m.header.stamp = fx.rt(ns)
            for s, rows in fx.SDH_SENSORS:
                mat = fx.TACTILE_MATRIX()
                mat.matrix_id, mat.cells_x, mat.cells_y = fx.SDH_MATRIX_ID[s], 6, rows
                mat.tactile_array = vals[s]
                m.tactile_matrix.append(mat)
            b.write("/dsa_controller/tactile_data", m, fx.rt(ns))
            for d in (0, 20_000_000) if k % 3 != 2 else (0,):
                js = JointState(name=[r for _h, r in fx.SDH_JOINTS], position=[0.1] * 7)
                js.header.stamp = fx.rt(ns + d - 1_000_000)
                b.write("/joint_states", js, fx.rt(ns + d - 1_000_000))
    os.rename(bag_path + ".tmp", bag_path)
size = os.path.getsize(bag_path) / 2**20
env = dict(os.environ, GRASPML_CONFIG_DIR=os.path.join(root, "configs"))
mapping = os.path.join(root, "tests", "fixtures", "data", "rosbag", "sdh_gap.json")
labels = bag_path[:-4] + ".labels.csv"
with open(labels, "w") as f:
    f.write("grasp_index,label\n0,stable\n")
best = 1e9
for _ in range(3):
    t = time.perf_counter()
    subprocess.run([gm, "ingest", bag_path, "-m", mapping, "-o", os.path.join(out, "g.h5"), "-q"], check=True, env=env)
    best = min(best, time.perf_counter() - t)
t = time.perf_counter()
count = 0
with rosbag.Bag(bag_path) as b:
    for _topic, _msg, _t in b.read_messages(topics=["/dsa_controller/tactile_data", "/joint_states"]):
        count += 1
py = time.perf_counter() - t
print(f"bag: {bag_path} ({size:.1f} MiB, {comp}, {count} messages)")
print(f"grasp-ml ingest (best of 3): {best:.2f} s  ({size / best:.1f} MiB/s, {count / best:.0f} msg/s)")
print(f"python3-rosbag read_messages: {py:.2f} s  ({size / py:.1f} MiB/s)")
