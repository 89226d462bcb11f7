"""grasp-ml record: simulated hands end to end through the real binary:
determinism for any thread count, crash safety under SIGKILL, summaries,
and every bad-input case of issue 3 (exit code, message, no file)."""
import json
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
                                stderr=subprocess.DEVNULL)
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

    def test_grid_stores_pose_and_quality(self):
        out = self.path("g.h5")
        run("record", "--hand", "sim:pjg", "--object", "box", "--strategy", "grid", "--grid", "2x1x2", "-o", out,
            "-q", *FAST, check=0)
        with h5py.File(out, "r") as f:
            self.assertEqual(int(f.attrs["sequence_count"]), 4)
            extra = [json.loads(e) for e in f["sequences/extra"][()]]
            pose = f["sequences/pose"][()]
        grid = [e["strategy"]["grid"] for e in extra]
        self.assertEqual([(g["x"], g["z"], g["theta_deg"]) for g in grid],
                         [(-0.05, 0.0, -180.0), (-0.05, 0.0, 0.0), (0.05, 0.0, -180.0), (0.05, 0.0, 0.0)])  # θ periodic
        for e, p, g in zip(extra, pose, grid):
            self.assertTrue(0.0 <= e["quality"] <= 1.0)
            self.assertAlmostEqual(p[0], g["x"])
            self.assertAlmostEqual(p[1], g["z"])
        self.assertEqual(len({e["force"] for e in extra}), 1)  # fixed physical parameters on a grid

    def test_existing_output_needs_append(self):
        out = self.path("e.h5")
        run("record", "--n", "1", "--seed", "1", "-o", out, "-q", *FAST, check=0)
        self.assertFails(["record", "--n", "1", "--seed", "2", "-o", out, *FAST], 2, r"exists; pass --append")
        p = run("record", "--n", "1", "--seed", "2", "-o", out, "--append", "--json", *FAST, check=0)
        self.assertIn('"file_sequences": 2', p.stdout)


def bridge_lines(n_grasps=2, labels=("stable", "unstable"), bad=None):
    """JSON-Lines for the sim_pjg hand spec (2 sensors 14x6, 1 joint)."""
    lines = []
    for g in range(n_grasps):
        lines.append(json.dumps({"type": "begin", "id": f"real-{g}", "object": "cup", "object_class": "cylinder",
                                 "strategy": "side", "pose": [0, 0, 0.05, 1, 0, 0, 0]}))
        for t in range(3):
            left = [float(g * 10 + t)] * 84
            right = [[float(t)] * 6 for _ in range(14)]  # nested rows are accepted too
            lines.append(json.dumps({"type": "sample", "t": 0.01 * t, "tactile": {"left": left, "right": right},
                                     "joints": [0.1 - 0.01 * t]}))
        lab = labels[g] if g < len(labels) else None
        lines.append(json.dumps({"type": "end", "label": lab}))
    if bad is not None:
        lines.insert(bad[0], bad[1])
    return "\n".join(lines) + "\n"


class BridgeTest(CliTest):
    def read(self, path):
        with h5py.File(path, "r") as f:
            n = int(f.attrs["sequence_count"])
            ids = [s.decode() if isinstance(s, bytes) else s for s in f["sequences/id"][:n]]
            return n, ids, f["sequences/label"][:n].tolist(), f["samples/tactile/left"][()], f["samples/tactile/right"][()]

    def test_stdin_records_grasps(self):
        out = self.path("b.h5")
        p = run("record", "--hand", "jsonl:-", "--bridge-hand", "sim_pjg", "-o", out, input=bridge_lines(), check=0)
        n, ids, labels, left, right = self.read(out)
        self.assertEqual((n, ids, labels), (2, ["real-0", "real-1"], [1, 0]))
        self.assertEqual(left.shape, (6, 14, 6))
        self.assertEqual(float(left[4, 3, 2]), 11.0)
        self.assertEqual(float(right[2, 13, 5]), 2.0)
        self.assertRegex(p.stderr, r"recorded 2 grasps \(1 stable, 1 unstable")

    def test_bad_line_reported_with_line_number_and_skipped(self):
        out = self.path("b.h5")
        bad = json.dumps({"type": "sample", "t": 0.5, "tactile": {"left": [0] * 83, "right": [0] * 84}, "joints": [0]})
        p = run("record", "--hand", "jsonl:-", "--bridge-hand", "sim_pjg", "-o", out,
                input=bridge_lines(bad=(3, bad)), check=0)
        self.assertRegex(p.stderr, r"stdin:4: sensor 'left' has 83 values, expected 14x6 = 84; line skipped")
        n, _, _, left, _ = self.read(out)
        self.assertEqual(n, 2)
        self.assertEqual(left.shape[0], 6)

    def test_bad_line_can_stop_the_recording_keeping_earlier_grasps(self):
        out = self.path("b.h5")
        lines = bridge_lines(n_grasps=2).splitlines()
        lines.insert(6, "{not json")
        self.assertFails(["record", "--hand", "jsonl:-", "--bridge-hand", "sim_pjg", "-o", out, "--stop-on-bad-line"],
                         1, r"stdin:7: invalid JSON", input="\n".join(lines) + "\n")
        n, ids, _, _, _ = self.read(out)
        self.assertEqual((n, ids), (1, ["real-0"]))

    def test_wrong_taxel_count_before_any_grasp_leaves_no_file(self):
        out = self.path("b.h5")
        bad = json.dumps({"type": "sample", "t": 0, "tactile": {"left": [0] * 10, "right": [0] * 84}, "joints": [0]})
        lines = bridge_lines(n_grasps=1).splitlines()
        lines[1] = bad
        self.assertFails(["record", "--hand", "jsonl:-", "--bridge-hand", "sim_pjg", "-o", out, "--stop-on-bad-line"],
                         1, r"stdin:2: sensor 'left' has 10 values, expected 14x6 = 84",
                         input="\n".join(lines) + "\n")
        self.assertNoLeftovers("b.h5")

    def test_loopback_tcp(self):
        import socket
        out = self.path("t.h5")
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        env = dict(os.environ, GRASPML_CONFIG_DIR=CONFIGS)
        proc = subprocess.Popen([BIN, "record", "--hand", f"jsonl:tcp://127.0.0.1:{port}", "--bridge-hand", "sim_pjg",
                                 "-o", out], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        data = bridge_lines(n_grasps=3, labels=("stable", "stable", "unstable"), bad=(2, '{"type": "sample"}'))
        deadline = time.time() + 30
        while True:
            try:
                c = socket.create_connection(("127.0.0.1", port), timeout=5)
                break
            except OSError:
                if time.time() > deadline:
                    proc.kill()
                    raise
                time.sleep(0.1)
        with c:
            c.sendall(data.encode())
        _, err = proc.communicate(timeout=60)
        self.assertEqual(proc.returncode, 0, err)
        self.assertRegex(err, r"tcp://127.0.0.1:%d:3: 'sample' needs a numeric time" % port)
        n, ids, labels, _, _ = self.read(out)
        self.assertEqual((n, labels), (3, [1, 1, 0]))

    def test_operator_labels_on_a_terminal(self):
        import pty
        out = self.path("o.h5")
        src = self.write("in.jsonl", bridge_lines(n_grasps=3, labels=(None, None, None)))
        pid, fd = pty.fork()
        if pid == 0:
            os.environ["GRASPML_CONFIG_DIR"] = CONFIGS
            os.execv("/bin/sh", ["sh", "-c", f'exec "{BIN}" record --hand jsonl:- --bridge-hand sim_pjg -o "{out}" < "{src}"'])
        answers = iter(["u", "maybe", "s", "d"])  # "maybe" is not an answer: asked again
        transcript = b""
        while True:
            try:
                chunk = os.read(fd, 4096)
            except OSError:
                break
            if not chunk:
                break
            transcript += chunk
            if chunk.rstrip().endswith(b"[d]iscard?"):
                os.write(fd, (next(answers) + "\n").encode())
        _, status = os.waitpid(pid, 0)
        self.assertEqual(os.waitstatus_to_exitcode(status), 0, transcript.decode(errors="replace"))
        self.assertIn(b"grasp 'real-0' (3 samples, cup) ended without a label", transcript)
        n, ids, labels, _, _ = self.read(out)
        self.assertEqual((n, ids, labels), (2, ["real-0", "real-1"], [0, 1]))


if __name__ == "__main__":
    unittest.main()
