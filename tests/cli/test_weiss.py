"""grasp-ml record --hand weiss:... end to end against the shipped emulator
(tools/hw_emulator.cpp: a DSACON32m on a pseudo-terminal and a WSG gripper on
127.0.0.1): grasps recorded into grasps.h5 that info and extract accept,
injected faults (CRC errors, dropped bytes, a disconnect in the middle of a
grasp, a firmware quirk), and wrong ports. Labels are scripted on stdin
(labels=stdin): per grasp one line to close (empty, or an object name) and
one line with the label."""
import json
import os
import subprocess
import sys
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, CliTest, run  # noqa: E402


def emulator_path():
    if os.environ.get("GRASPML_HW_EMULATOR"):
        return os.environ["GRASPML_HW_EMULATOR"]
    # build/apps/grasp-ml/grasp-ml -> build/tools/graspml-hw-emulator
    return os.path.join(os.path.dirname(os.path.abspath(BIN)), "..", "..", "tools", "graspml-hw-emulator")


# Fast motions and a short hold keep each grasp around half a second.
FAST = "labels=stdin,home=false,hold=0.1,fps=50,wsg.grasp_speed_mm_s=300,wsg.release_speed_mm_s=400,faults.reconnect_delay_s=0.1"


class Emulator:
    def __init__(self, *args):
        self.p = subprocess.Popen([emulator_path(), "--exit-after", "60", *map(str, args)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        info = json.loads(self.p.stdout.readline())
        self.dsa, self.port = info["dsa"], info["wsg_port"]

    def hand(self, extra=""):
        return f"weiss:wsg=127.0.0.1:{self.port},dsa={self.dsa},{FAST}" + ("," + extra if extra else "")

    def close(self):
        self.p.terminate()
        self.p.wait(timeout=10)
        self.p.stdout.close()
        self.p.stderr.close()


class WeissTest(CliTest):
    def setUp(self):
        super().setUp()
        self.emus = []

    def tearDown(self):
        for e in self.emus:
            e.close()
        super().tearDown()

    def emulator(self, *args):
        e = Emulator(*args)
        self.emus.append(e)
        return e

    def record(self, emu, labels, extra="", code=0, *more):
        out = self.path("g.h5")
        p = run("record", "--hand", emu.hand(extra), "-o", out, *more, input=labels, timeout=60)
        self.assertEqual(p.returncode, code, p.stderr)
        return out, p

    def test_records_grasps_that_info_and_extract_accept(self):
        emu = self.emulator("--object-width", "40,60,30")
        out, p = self.record(emu, "\ns\nmug\nu\n\nd\nq\n", "home=true")
        self.assertIn("2 recorded, 1 discarded", p.stderr)
        info = run("info", out, "--json", check=0)
        j = json.loads(info.stdout)
        text = json.dumps(j)
        self.assertIn("wrt102", text)
        with h5py.File(out) as f:
            self.assertEqual(len(f["sequences/length"]), 2)
            self.assertEqual(list(f["sequences/label"][:]), [1, 0])
            objs = [o.decode() if isinstance(o, bytes) else o for o in f["sequences/object"][:]]
            self.assertEqual(objs, ["object", "mug"])
            off, length = f["sequences/offset"][:], f["sequences/length"][:]
            width = f["samples/joints"][:, 0]
            left, right = f["samples/tactile/left"][:], f["samples/tactile/right"][:]
            for k, w_obj in enumerate([40.0, 60.0]):
                w = width[off[k]:off[k] + length[k]]
                self.assertGreater(w[0], w_obj + 10)           # recorded while closing
                self.assertTrue(np.all(np.diff(w) <= 1e-3))     # the fingers only close
                self.assertAlmostEqual(float(w[-1]), w_obj, places=3)  # held at the object
                L = left[off[k]:off[k] + length[k]]
                self.assertEqual(L[0].max(), 0)                 # no pressure before contact
                self.assertGreater(L[-1].max(), 1000)           # pressure after contact
            # Pad identity survives the mapping: the emulator presses pad 0 (left)
            # higher (row ~4.5) than pad 1 (right, row ~8.5).
            self.assertLess(self.centroid_row(left[-1]), self.centroid_row(right[-1]))
        feats = self.path("f.h5")
        run("extract", out, "--features", "moments", "--samples", "all", "-o", feats, "-q", check=0)
        with h5py.File(feats) as f:
            self.assertEqual(f["X"].shape[0], int(sum(length)))  # one row per recorded frame

    @staticmethod
    def centroid_row(img):
        rows = np.arange(img.shape[0])[:, None]
        return float((img * rows).sum() / img.sum())

    def test_crc_errors_and_dropped_bytes_are_counted_and_skipped(self):
        emu = self.emulator("--object-width", "45", "--dsa-crc-error-every", "4", "--dsa-drop-bytes-every", "7")
        out, p = self.record(emu, "\ns\n\nu\nq\n")
        self.assertRegex(p.stderr, r"DSACON32m on '.*': \d+ packet\(s\) with a bad CRC skipped")
        self.assertRegex(p.stderr, r"DSACON32m: [1-9]\d* packets with bad CRC")
        self.assertIn("2 recorded, 0 discarded", p.stderr)
        with h5py.File(out) as f:
            self.assertEqual(len(f["sequences/length"]), 2)
            extra = [json.loads(e) for e in f["sequences/extra"][:]]
        self.assertGreater(sum(e["dsa_crc_errors"] for e in extra), 0)

    def test_corrupted_gripper_replies_are_asked_again(self):
        emu = self.emulator("--object-width", "45", "--wsg-crc-error-every", "5")
        out, p = self.record(emu, "\ns\n\nu\nq\n")
        self.assertRegex(p.stderr, r"WSG gripper at 127\.0\.0\.1:\d+: reply with a bad CRC skipped")
        self.assertRegex(p.stderr, r"WSG: [1-9]\d* replies with bad CRC")
        self.assertIn("2 recorded, 0 discarded", p.stderr)

    def test_disconnect_mid_grasp_keeps_earlier_grasps_and_exits(self):
        emu = self.emulator("--wsg-disconnect-in-grasp", "3")
        out, p = self.record(emu, "\ns\n\nu\n\n\n", "on_lost=exit", 1)
        self.assertRegex(p.stderr, r"grasp 3 discarded: WSG gripper at 127\.0\.0\.1:\d+.*(closed|lost)")
        self.assertIn("2 earlier grasp(s) are kept", p.stderr)
        info = run("info", out, check=0)
        self.assertRegex(info.stdout, r"sequences: 2\b")
        with h5py.File(out) as f:
            self.assertEqual(list(f["sequences/label"][:]), [1, 0])
        self.assertNoLeftovers()

    def test_disconnect_mid_grasp_reconnects_and_acknowledges_fast_stop(self):
        emu = self.emulator("--wsg-disconnect-in-grasp", "2")
        out, p = self.record(emu, "\ns\n\n\nu\n", "n=3")
        self.assertIn("grasp 2 discarded", p.stderr)
        self.assertIn("fast stop acknowledged", p.stderr)
        self.assertIn("reconnected", p.stderr)
        with h5py.File(out) as f:
            self.assertEqual(list(f["sequences/label"][:]), [1, 0])
            ids = [i.decode() if isinstance(i, bytes) else i for i in f["sequences/id"][:]]
        self.assertEqual(ids, ["weiss-1", "weiss-3"])

    def test_silent_gripper_fast_stop_then_reconnect(self):
        emu = self.emulator("--wsg-silent-in-grasp", "1")
        out, p = self.record(emu, "\n\nu\n", "n=2,wsg.timeout_s=0.6")
        self.assertRegex(p.stderr, r"grasp 1 discarded: WSG gripper at 127\.0\.0\.1:\d+ did not answer")
        self.assertIn("fast stop issued", p.stderr)
        self.assertIn("reconnected", p.stderr)
        with h5py.File(out) as f:
            self.assertEqual(list(f["sequences/label"][:]), [0])

    def test_silent_tactile_controller_ends_grasp_as_discarded(self):
        emu = self.emulator("--dsa-silent-in-grasp", "1", "--dsa-silent-seconds", "1.0")
        out, p = self.record(emu, "\n\ns\n", "n=2,timeout=0.5")
        self.assertRegex(p.stderr, r"grasp 1 discarded: DSACON32m on '.*' sent no valid frame")
        self.assertIn("fast stop acknowledged", p.stderr)
        with h5py.File(out) as f:
            self.assertEqual(list(f["sequences/label"][:]), [1])

    def test_firmware_quirk_swapped_pads_fixed_by_pad_order(self):
        emu = self.emulator("--quirk", "swap-pads", "--quirk", "rle")
        out, p = self.record(emu, "\ns\nq\n", "pads=right/left")
        with h5py.File(out) as f:
            left, right = f["samples/tactile/left"][-1], f["samples/tactile/right"][-1]
        self.assertLess(self.centroid_row(left), self.centroid_row(right))

    def test_wrong_device_or_port_fails_before_recording(self):
        out = self.path("g.h5")
        self.assertFails(["record", "--hand", "weiss:wsg=127.0.0.1:1000,dsa=/nonexistent/tty,labels=stdin", "-o", out],
                         1, r"DSACON32m: cannot open serial port '/nonexistent/tty': No such file")
        self.assertFails(["record", "--hand", "weiss:wsg=127.0.0.1:1000,dsa=/dev/null,labels=stdin", "-o", out],
                         1, r"'/dev/null' is not a serial port")
        emu = self.emulator()
        # A port nobody listens on: the emulator's own port + 1 is very likely free; bind one to be sure.
        import socket
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
        s.close()
        self.assertFails(["record", "--hand", f"weiss:wsg=127.0.0.1:{free},dsa={emu.dsa},labels=stdin", "-o", out],
                         1, rf"WSG gripper at 127\.0\.0\.1:{free}: cannot connect")
        self.assertFails(["record", "--hand", "weiss:dsa=/dev/ttyACM0", "-o", out], 2, r"needs wsg=HOST:PORT")
        self.assertFails(["record", "--hand", f"weiss:wsg=127.0.0.1:{emu.port},dsa={emu.dsa},labels=stdin,pads=left",
                          "-o", out], 1, r"pad_order names 1 matrices but the DSACON32m reports 2")
        self.assertNoLeftovers("g.h5")

    def test_no_terminal_for_labels_is_an_error_before_recording(self):
        emu = self.emulator()
        out = self.path("g.h5")
        # A new session has no controlling terminal, so /dev/tty cannot open.
        p = subprocess.run([BIN, "record", "--hand", f"weiss:wsg=127.0.0.1:{emu.port},dsa={emu.dsa}", "-o", out],
                           capture_output=True, text=True, start_new_session=True, timeout=60, stdin=subprocess.DEVNULL)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("no terminal (/dev/tty) to label grasps on", p.stderr)
        self.assertNoLeftovers("g.h5")


if __name__ == "__main__":
    unittest.main()
