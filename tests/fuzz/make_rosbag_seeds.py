#!/usr/bin/python3
"""Seed corpus of fuzz_data_rosbag_ingest: small bags written by Debian's
python3-rosbag for the two mappings of the fuzz target (uncompressed, bz2 and
lz4 chunks; TactileState + events + labels; TactileSensor + gap rule).
  /usr/bin/python3 tests/fuzz/make_rosbag_seeds.py"""
import importlib.util
import os

import genpy
import rosbag
from sensor_msgs.msg import ChannelFloat32, JointState
from std_msgs.msg import Bool, String

here = os.path.dirname(os.path.abspath(__file__))
spec = importlib.util.spec_from_file_location(
    "fx", os.path.join(here, "..", "fixtures", "data", "rosbag", "make_rosbag_fixtures.py"))
fx = importlib.util.module_from_spec(spec)
spec.loader.exec_module(fx)
out = os.path.join(here, "corpus", "fuzz_data_rosbag_ingest")
os.makedirs(out, exist_ok=True)


def t(ms):
    return genpy.Time(100 + ms // 1000, (ms % 1000) * 1_000_000)


def joint(ms, w):
    m = JointState(name=["w", "other"], position=[w, 1.0])
    m.header.stamp = t(ms)
    return m


def events_bag(path, compression):
    with rosbag.Bag(path, "w", compression=compression, chunk_threshold=1024) as b:
        b.write("/ev", String(data="begin"), t(5))
        for k in range(6):
            for topic, name in (("/tac", "l"), ("/tac_r", "r")):
                m = fx.TACTILE_STATE()
                m.header.stamp = t(10 + 20 * k + (3 if name == "r" else 0))
                m.sensors = [ChannelFloat32(name=name, values=[float(k), 2.0, 3.0, 4095.0])]
                b.write(topic, m, t(10 + 20 * k + 4))
            b.write("/js", joint(8 + 20 * k, 0.05 - 0.001 * k), t(8 + 20 * k))
            if k == 2:
                b.write("/ev", String(data="end"), t(60))
                b.write("/lab", Bool(data=True), t(62))
                b.write("/ev", String(data="begin"), t(65))
        b.write("/ev", String(data="end"), t(130))
        b.write("/lab", Bool(data=False), t(131))


def gap_bag(path, compression):
    with rosbag.Bag(path, "w", compression=compression) as b:
        for k in range(7):
            ms = 10 + 30 * k + (400 if k >= 4 else 0)
            m = fx.TACTILE_SENSOR()
            m.header.stamp = t(ms)
            for mid in (1, 0):
                mat = fx.TACTILE_MATRIX()
                mat.matrix_id, mat.cells_x, mat.cells_y = mid, 2, 2
                mat.tactile_array = [k, -k, 100 * mid, 4095]
                m.tactile_matrix.append(mat)
            b.write("/dsa", m, t(ms))
            b.write("/js", joint(ms - 5, 20.0 + k), t(ms - 5))


events_bag(os.path.join(out, "events_none.bag"), "none")
events_bag(os.path.join(out, "events_bz2.bag"), "bz2")
events_bag(os.path.join(out, "events_lz4.bag"), "lz4")
gap_bag(os.path.join(out, "gap_none.bag"), "none")
gap_bag(os.path.join(out, "gap_bz2.bag"), "bz2")
