"""grasp-ml record: simulated hands end to end through the real binary:
determinism for any thread count, crash safety under SIGKILL, summaries,
and every bad-input case of issue 3 (exit code, message, no file)."""
import os
import signal
import subprocess
import sys
import time
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, CONFIGS, CliTest, run  # noqa: E402

FAST = ["--set", "protocol.rotate_axes=[]"]  # skip the rotations where a test does not need labels


def contents(path):
    """Every dataset and attribute of an HDF5 file, for exact comparison."""
    out = {}
    with h5py.File(path, "r") as f:
        for k, v in f.attrs.items():
            out["@" + k] = v
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = obj[()]
                for k, v in obj.attrs.items():
                    out[name + "@" + k] = v
        f.visititems(visit)
    return out


class RecordTest(CliTest):
    def test_same_seed_same_file_for_any_thread_count(self):
        a, b = self.path("a.h5"), self.path("b.h5")
        args = ["record", "--hand", "sim:pjg", "--object", "box", "--strategy", "side", "--n", "5", "--seed", "11",
                "--created", "2026-01-01T00:00:00Z"]
        run(*args, "-o", a, "--threads", "1", check=0)
        p = run(*args, "-o", b, "--threads", "2", check=0)
        ca, cb = contents(a), contents(b)
        self.assertEqual(sorted(ca), sorted(cb))
        for k in ca:
            x, y = ca[k], cb[k]
            if isinstance(x, np.ndarray):
                self.assertTrue(np.array_equal(x, y), k)
            else:
                self.assertEqual(x, y, k)
        with h5py.File(a, "r") as f:
            self.assertEqual(f.attrs["sequence_count"], 5)
            self.assertEqual(f["samples/tactile/left"].shape[1:], (14, 6))
            ids = [s.decode() if isinstance(s, bytes) else s for s in f["sequences/id"][()]]
            self.assertEqual(ids, [f"s11-{i:06d}" for i in range(5)])
        self.assertRegex(p.stderr, r"recorded 5 grasps \(\d+ stable, \d+ unstable")
        self.assertRegex(p.stderr, r"box: 5 ")

    def test_sigkill_mid_recording_keeps_earlier_grasps(self):
        out = self.path("k.h5")
        env = dict(os.environ, GRASPML_CONFIG_DIR=CONFIGS)
        proc = subprocess.Popen([BIN, "record", "--hand", "sim:pjg", "--n", "200", "--seed", "5", "--threads", "1",
                                 "-o", out, "-q", *FAST], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
        deadline = time.time() + 240
        while not os.path.exists(out) and time.time() < deadline and proc.poll() is None:
            time.sleep(0.2)
        self.assertTrue(os.path.exists(out), "the recorder never created its file")
        time.sleep(3.0)  # a few more grasps, then kill it in the middle of one
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        with h5py.File(out, "r") as f:
            n = int(f.attrs["sequence_count"])
            self.assertGreaterEqual(n, 1)
            self.assertLess(n, 200)
            lengths = f["sequences/length"][:n]
            offsets = f["sequences/offset"][:n]
            self.assertTrue(np.all(lengths > 0))
            self.assertEqual(int(offsets[-1] + lengths[-1]) <= f["samples/time"].shape[0], True)
            left = f["samples/tactile/left"][: int(offsets[-1] + lengths[-1])]
            self.assertTrue(np.isfinite(left).all())
        # The killed file is still a valid grasps.h5 for the toolkit and can be appended to.
        p = run("record", "--hand", "sim:pjg", "--n", "1", "--seed", "6", "-o", out, "--append", "-q", *FAST)
        self.assertEqual(p.returncode, 0, p.stderr)
        with h5py.File(out, "r") as f:
            self.assertEqual(int(f.attrs["sequence_count"]), n + 1)

    def test_sigint_finishes_cleanly(self):
        out = self.path("i.h5")
        env = dict(os.environ, GRASPML_CONFIG_DIR=CONFIGS)
        proc = subprocess.Popen([BIN, "record", "--n", "200", "--seed", "5", "--threads", "1", "-o", out, *FAST],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 240
        while not os.path.exists(out) and time.time() < deadline:
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
        self.assertEqual(proc.returncode, 0, err)
        self.assertRegex(err, r"interrupted")
        with h5py.File(out, "r") as f:
            self.assertGreaterEqual(int(f.attrs["sequence_count"]), 1)
        self.assertNoLeftovers()

    def test_bad_input(self):
        out = self.path("bad.h5")
        cases = [
            (["--hand", "sim:pjx"], 2, r"unknown hand 'sim:pjx' \(did you mean 'sim:pjg'\?\)"),
            (["--hand", "robotiq"], 2, r"unknown hand 'robotiq'"),
            (["--object", "cylnder"], 2, r"unknown object 'cylnder' \(did you mean 'cylinder'\?\)"),
            (["--strategy", "sid"], 2, r"unknown strategy 'sid' \(did you mean 'side'\?\)"),
            (["--mass", "-0.3"], 2, r"mass must be positive"),
            (["--scale", "0"], 2, r"scale must be in"),
            (["--strategy", "grid", "--grid", "11x0x25"], 2, r"grid size must be positive"),
            (["--strategy", "grid", "--grid", "11x11"], 2, r"NX x NZ x NTHETA"),
            (["--set", "sim.nconmaxx=4"], 2, r"nconmax"),
            (["--set", "sim.nconmax=4", *FAST], 1, r"grasp 0 .*contact buffers overflowed.*nconmax"),
        ]
        for args, code, pattern in cases:
            with self.subTest(args=args):
                self.assertFails(["record", "--n", "2", "-o", out, *args], code, pattern)
                self.assertNoLeftovers("bad.h5")

    def test_existing_output_needs_append(self):
        out = self.path("e.h5")
        run("record", "--n", "1", "--seed", "1", "-o", out, "-q", *FAST, check=0)
        self.assertFails(["record", "--n", "1", "--seed", "2", "-o", out, *FAST], 2, r"exists; pass --append")
        p = run("record", "--n", "1", "--seed", "2", "-o", out, "--append", "--json", *FAST, check=0)
        self.assertIn('"file_sequences": 2', p.stdout)


if __name__ == "__main__":
    unittest.main()
