"""End-to-end tests of `grasp-ml ingest` on ROS 1 bags (docs/rosbag.md).

The acceptance criterion of issue 11 (item 5): a bag written by an
independent implementation (Debian's python3-rosbag / genpy, in
tests/fixtures/data/rosbag/make_rosbag_fixtures.py) ingests into the same
grasps.h5 content as the equivalent CSV computed from the same arrays:
tactile frames, joints, labels, timestamps, ids, objects. Plus format
detection by magic, stdin, and every bad-input case (exit 1, file and byte
offset or topic named, no output left behind)."""
import importlib.util
import os
import shutil
import struct
import sys
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CONFIGS, FIXTURES, CliTest, run  # noqa: E402

RB = os.path.join(FIXTURES, "data", "rosbag")
WRT_MAP = os.path.join(CONFIGS, "ingest", "rosbag_wrt102.json")
SDH_MAP = os.path.join(RB, "sdh_gap.json")


def have_rosbag():
    try:
        return importlib.util.find_spec("rosbag") is not None and importlib.util.find_spec("genpy") is not None
    except Exception:
        return False


def make_fixtures_module():
    spec = importlib.util.spec_from_file_location("make_rosbag_fixtures", os.path.join(RB, "make_rosbag_fixtures.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def grasps_content(path):
    """What must agree between the bag and the CSV ingest."""
    with h5py.File(path, "r") as f:
        out = {"time": f["samples/time"][()], "joints": f["samples/joints"][()]}
        for s in f["samples/tactile"]:
            out["tactile/" + s] = f["samples/tactile/" + s][()]
        for k in ("id", "label", "length", "offset", "object", "object_class", "session", "strategy"):
            out[k] = f["sequences/" + k][()]
    return out


class RosbagEquivalence(CliTest):
    def ingest(self, inp, mapping, session, out, *extra):
        run("ingest", inp, "-m", mapping, "--session", session, "-o", out, "-q", *extra, check=0)
        return out

    def assertSameContent(self, bag_h5, csv_h5):
        a, b = grasps_content(bag_h5), grasps_content(csv_h5)
        self.assertEqual(sorted(a), sorted(b))
        for k in a:
            if k == "time":
                np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-9, err_msg=k)
            else:
                self.assertTrue(np.array_equal(a[k], b[k]), f"{k} differs: {a[k][:5]} vs {b[k][:5]}")
        self.assertGreater(len(a["id"]), 1)
        self.assertGreater(a["time"].size, 10)

    def test_wrt102_bz2_bag_equals_csv(self):
        bag = self.ingest(os.path.join(RB, "wrt102.bag"), WRT_MAP, "rec1", self.path("bag.h5"))
        csv = self.ingest(os.path.join(RB, "wrt102.csv"), os.path.join(CONFIGS, "ingest", "long_csv.json"), "rec1",
                          self.path("csv.h5"))
        self.assertSameContent(bag, csv)
        c = grasps_content(bag)
        self.assertEqual([x.decode() for x in c["id"]], ["rec1_0", "rec1_1", "rec1_2"])
        self.assertEqual(list(c["label"]), [1, 0, 1])  # from /grasp_label, after each grasp
        # opening in mm (scale 1000 of the metres on /joint_states), within the gripper's range
        self.assertTrue(np.all((c["joints"] > 40) & (c["joints"] < 90)))
        with h5py.File(bag, "r") as f:
            self.assertIn(b'"grasp_index":0', f["sequences/extra"][0])

    def test_sdh_lz4_bag_with_gap_rule_and_label_file_equals_csv(self):
        probe = run("ingest", os.path.join(RB, "sdh.bag"), "-m", SDH_MAP, "-o", self.path("probe.h5"), "-q")
        if probe.returncode != 0 and "without liblz4" in probe.stderr:
            self.skipTest("grasp-ml built without liblz4 (liblz4-dev)")
        bag = self.ingest(os.path.join(RB, "sdh.bag"), SDH_MAP, "rec2", self.path("bag.h5"))
        csv = self.ingest(os.path.join(RB, "sdh.csv"), os.path.join(RB, "sdh_long_csv.json"), "rec2", self.path("csv.h5"))
        self.assertSameContent(bag, csv)
        c = grasps_content(bag)
        # the 2-frame burst (grasp 1) is below min_frames; its index stays taken
        self.assertEqual([x.decode() for x in c["id"]], ["rec2_0", "rec2_2", "rec2_3"])
        self.assertEqual([x.decode() for x in c["object"]], ["ball", "cup", "ball"])
        self.assertEqual(list(c["length"]), [12, 12, 12])

    def test_regenerated_uncompressed_bags_equal_the_committed_csv(self):
        if not have_rosbag():
            self.skipTest("python3-rosbag / python3-genpy not installed")
        gen = make_fixtures_module()
        out = self.path("gen")
        os.makedirs(out)
        gen.make_wrt102(out, "none")
        gen.make_sdh(out, "none")
        # the generator is deterministic: its CSVs are the committed ones
        for name in ("wrt102.csv", "sdh.csv", "sdh.labels.csv"):
            with open(os.path.join(out, name), "rb") as a, open(os.path.join(RB, name), "rb") as b:
                self.assertEqual(a.read(), b.read(), name)
        self.assertSameContent(self.ingest(os.path.join(out, "wrt102.bag"), WRT_MAP, "rec1", self.path("w.h5")),
                               self.ingest(os.path.join(RB, "wrt102.csv"),
                                           os.path.join(CONFIGS, "ingest", "long_csv.json"), "rec1", self.path("wc.h5")))
        self.assertSameContent(self.ingest(os.path.join(out, "sdh.bag"), SDH_MAP, "rec2", self.path("s.h5")),
                               self.ingest(os.path.join(RB, "sdh.csv"), os.path.join(RB, "sdh_long_csv.json"), "rec2",
                                           self.path("sc.h5")))

    def test_bag_found_by_magic_whatever_its_name_and_from_stdin(self):
        dat = self.path("recording.dat")
        shutil.copy(os.path.join(RB, "wrt102.bag"), dat)
        ref = self.ingest(os.path.join(RB, "wrt102.bag"), WRT_MAP, "rec1", self.path("ref.h5"))
        by_magic = self.ingest(dat, WRT_MAP, "rec1", self.path("magic.h5"))
        self.assertSameContent(by_magic, ref)
        with open(os.path.join(RB, "wrt102.bag"), "rb") as f:
            data = f.read()
        run("ingest", "-", "-m", WRT_MAP, "--session", "rec1", "-o", self.path("stdin.h5"), "-q", input=data, check=0)
        self.assertSameContent(self.path("stdin.h5"), ref)
        self.assertSameContent(self.ingest(dat, WRT_MAP, "rec1", self.path("fmt.h5"), "--format", "rosbag"), ref)


class RosbagBadInput(CliTest):
    def bag_bytes(self, name="wrt102.bag"):
        with open(os.path.join(RB, name), "rb") as f:
            return f.read()

    def bad(self, data, pattern, mapping=WRT_MAP, name="bad.bag"):
        p = self.path(name)
        with open(p, "wb") as f:
            f.write(data)
        self.assertFails(["ingest", p, "-m", mapping, "-o", self.path("out.h5")], 1, pattern)
        self.assertNoLeftovers("out.h5")

    def test_truncated_bags(self):
        data = self.bag_bytes()
        for cut in (20, 4200, 4096 + 4 + 30, len(data) // 2, len(data) - 7):
            with self.subTest(cut=cut):
                self.bad(data[:cut], r"bad\.bag: (record at byte \d+: truncated record|byte \d+: file ends early"
                                     r"|record at byte \d+: index_pos \d+ lies past the end)")

    def test_bad_header_field_length(self):
        data = bytearray(self.bag_bytes())
        # the first field of the bag header record (at byte 13) declares more than its header holds
        hlen = struct.unpack_from("<I", data, 13)[0]
        struct.pack_into("<I", data, 17, hlen + 100)
        self.bad(bytes(data), r"bad\.bag: record at byte 13: header field at header offset 0 declares \d+ bytes.*bad header field length")

    def test_unknown_compression(self):
        data = self.bag_bytes()
        self.assertIn(b"compression=bz2", data)
        self.bad(data.replace(b"compression=bz2", b"compression=xz2", 1),
                 r"bad\.bag: record at byte \d+: unknown chunk compression 'xz2'")

    def test_corrupt_bz2_chunk(self):
        data = bytearray(self.bag_bytes())
        i = data.index(b"BZh9") + 200
        data[i:i + 16] = b"\x00" * 16
        self.bad(bytes(data), r"bad\.bag: record at byte \d+: (bz2 chunk data are corrupt|chunk inflates)")

    def test_missing_topic(self):
        # the shipped SDH mapping expects /grasp_event, which the fixture bag has not
        self.assertFails(["ingest", os.path.join(RB, "sdh.bag"), "-m", os.path.join(CONFIGS, "ingest", "rosbag_sdh.json"),
                          "-o", self.path("out.h5")], 1, r"sdh\.bag: bag has no topic '/grasp_event' \(grasp events")
        self.assertNoLeftovers("out.h5")

    def test_not_a_bag_and_no_rosbag_section(self):
        self.assertFails(["ingest", os.path.join(RB, "wrt102.csv"), "--format", "rosbag", "-m", WRT_MAP,
                          "-o", self.path("out.h5")], 1, r"wrt102\.csv: byte 0: not a ROS bag")
        self.assertFails(["ingest", os.path.join(RB, "wrt102.bag"), "--hand", "wrt102", "-o", self.path("out.h5")], 2,
                         r"needs a mapping with a \"rosbag\" section")
        self.assertNoLeftovers("out.h5")

    def test_label_file_index_out_of_range(self):
        shutil.copy(os.path.join(RB, "sdh.bag"), self.path("s.bag"))
        self.write("s.labels.csv", "grasp_index,label\n0,stable\n7,unstable\n")
        self.assertFails(["ingest", self.path("s.bag"), "-m", SDH_MAP, "-o", self.path("out.h5")], 1,
                         r"s\.labels\.csv:3: grasp_index 7 but the bag has 4 grasps")
        self.assertNoLeftovers("out.h5")

    def test_append_keeps_the_file_as_it_was_when_a_bag_is_bad(self):
        out = self.path("grasps.h5")
        run("ingest", os.path.join(RB, "wrt102.bag"), "-m", WRT_MAP, "--session", "a", "--append", "-o", out, check=0)
        before = grasps_content(out)
        data = self.bag_bytes()
        with open(self.path("cut.bag"), "wb") as f:
            f.write(data[:len(data) - 3000])
        self.assertFails(["ingest", self.path("cut.bag"), "-m", WRT_MAP, "--session", "b", "--append", "-o", out], 1,
                         r"cut\.bag")
        after = grasps_content(out)  # HDF5 bytes change on opening; the content may not
        self.assertEqual(len(after["id"]), 3)
        for k in before:
            self.assertTrue(np.array_equal(before[k], after[k]), k)

    def test_message_shorter_than_its_fields(self):
        if not have_rosbag():
            self.skipTest("python3-rosbag / python3-genpy not installed")
        import genpy
        import rosbag
        from sensor_msgs.msg import JointState
        gen = make_fixtures_module()
        p = self.path("short.bag")
        with rosbag.Bag(p, "w") as b:
            m = gen.TACTILE_STATE()
            m.header.stamp = genpy.Time(1, 0)
            m.sensors = [gen.ChannelFloat32(name="left_pad", values=[1.0] * 84)]
            import io
            buf = io.BytesIO()
            m.serialize(buf)
            raw = buf.getvalue()[:-10]  # the last values are missing
            b.write("/wrt/tactile_left", (gen.TACTILE_STATE._type, raw, gen.TACTILE_STATE._md5sum, gen.TACTILE_STATE),
                    genpy.Time(1, 0), raw=True)
            js = JointState(name=["gripper_width"], position=[0.05])
            js.header.stamp = genpy.Time(1, 0)
            b.write("/joint_states", js, genpy.Time(1, 0))
        self.assertFails(["ingest", p, "-m", WRT_MAP, "-o", self.path("out.h5")], 1,
                         r"short\.bag: chunk at byte \d+, record at offset \d+ of its uncompressed data \(topic "
                         r"'/wrt/tactile_left'\): tactile_msgs/TactileState message is \d+ bytes, shorter than its "
                         r"fields: 'sensors\[\]\.values' needs 336 bytes")
        self.assertNoLeftovers("out.h5")


if __name__ == "__main__":
    unittest.main()
