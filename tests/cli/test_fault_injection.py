"""Fault injection (issue 13): SIGKILL at many seeded points during durable
appends, and a full disk during writes and appends. After every fault each
sequence finished before it reads back intact and the file passes `info`.

The appender under test is the one every recorder uses (GraspFileAppender),
driven through `grasp-ml ingest --append`; the recorder's own kill test is in
test_record.py. GRASPML_KILL_POINTS sets the number of kill points (default 200)."""
import json
import os
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, FIXTURES, SRC, CliTest, run  # noqa: E402

KILL_POINTS = int(os.environ.get("GRASPML_KILL_POINTS", "200"))


def sequence(i, T=12):
    rnd = random.Random(1000 + i)
    samples = [{"time": t * 0.01,
                "tactile": {"left": [rnd.randint(0, 4095) for _ in range(84)],
                            "right": [rnd.randint(0, 4095) for _ in range(84)]},
                "joints": [50.0 - t]} for t in range(T)]
    return {"id": f"s{i}", "label": "stable" if i % 3 else "unstable", "object": "box", "samples": samples}


def check_intact(test, path, seqs):
    """Every committed sequence equals what was sent; returns the committed ids."""
    with h5py.File(path, "r") as f:
        k = int(f.attrs["sequence_count"])
        ids = [x.decode() for x in f["sequences/id"][:k]]
        off, ln = f["sequences/offset"][:k], f["sequences/length"][:k]
        left = f["samples/tactile/left"]
        joints = f["samples/joints"]
        for j, sid in enumerate(ids):
            want = seqs[int(sid[1:])]["samples"]
            test.assertEqual(ln[j], len(want), sid)
            got = left[off[j]:off[j] + ln[j]].reshape(ln[j], -1)
            np.testing.assert_array_equal(got, np.array([s["tactile"]["left"] for s in want], np.float32), sid)
            np.testing.assert_array_equal(joints[off[j]:off[j] + ln[j], 0], [s["joints"][0] for s in want])
    return ids


class KillPoints(CliTest):
    def test_sigkill_at_seeded_points(self):
        rnd = random.Random(13)
        out = self.path("rec.h5")
        seqs = [sequence(i) for i in range(KILL_POINTS * 4 + 10)]
        committed = []
        lines = [json.dumps(s) + "\n" for s in seqs]
        for point in range(KILL_POINTS):
            p = subprocess.Popen([BIN, "ingest", "-", "--append", "-v", "--hand", "wrt102", "-o", out],
                                 stdin=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            start = len(committed)
            burst = lines[start:start + rnd.randint(1, 6)]
            try:
                p.stdin.write("".join(burst))
                p.stdin.flush()
            except BrokenPipeError:
                self.fail(f"kill point {point}: appender died early: {p.communicate()[1]}")
            # Kill points: during start-up / file creation (r = 0), or a few
            # milliseconds after the r-th sequence was reported durable, i.e.
            # in the middle of the next append.
            r = rnd.randint(0, len(burst))
            reported = []
            if r == 0:
                time.sleep(rnd.uniform(0.0, 0.03))
            else:
                while len(reported) < r:
                    line = p.stderr.readline()
                    if not line:
                        break
                    reported += re.findall(r"appended (s\d+)", line)
                time.sleep(rnd.uniform(0.0, 0.004))
            p.send_signal(signal.SIGKILL)
            _, err = p.communicate()
            reported += re.findall(r"appended (s\d+)", err)
            ids = check_intact(self, out, seqs) if os.path.exists(out) else []
            # Nothing reported as durable may be missing, and the file stays in order.
            self.assertEqual(ids[:start], committed, f"kill point {point}: earlier sequences changed")
            for r in reported:
                self.assertIn(r, ids, f"kill point {point}: reported {r} lost")
            committed = ids
        self.assertEqual(run("info", out).returncode, 0)
        self.assertGreater(len(committed), KILL_POINTS // 4)
        # No temporary files survive from the killed creations.
        self.assertFalse([f for f in os.listdir(self.tmp) if ".tmp" in f and not f.startswith(".rec.h5.tmp")])


def bridge_lines(seq):
    """The grasp `seq` as JSON-Lines bridge messages (docs/bridge-protocol.md)."""
    out = [json.dumps({"type": "begin", "id": seq["id"], "object": seq["object"]})]
    for smp in seq["samples"]:
        out.append(json.dumps({"type": "sample", "t": smp["time"], "tactile": smp["tactile"], "joints": smp["joints"]}))
    out.append(json.dumps({"type": "end", "label": seq["label"]}))
    return "\n".join(out) + "\n"


class RecorderKillPoints(CliTest):
    """The recorder itself (`grasp-ml record`: Recorder + driver + appender)
    killed at seeded points: through the JSON-Lines bridge (the path real
    hands take) and with the simulated parallel-jaw hand."""

    def kill_loop(self, points, start_cmd, feed, settle, finish_every=0):
        """Start, feed and SIGKILL the recorder `points` times. With
        finish_every = k, every k-th point instead closes stdin and lets the
        recorder end normally, so the file grows however slowly a loaded
        machine starts processes (a kill within `settle` seconds of the start
        may always come before the first commit)."""
        rnd = random.Random(31)
        out = self.path("rec.h5")
        committed = []
        for point in range(points):
            cmd = start_cmd(out) + (["--append"] if os.path.exists(out) else [])
            p = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                 text=True)
            try:
                feed(p, len(committed), rnd)
            except BrokenPipeError:
                self.fail(f"kill point {point}: recorder died early: {p.communicate()[1]}")
            delay = rnd.uniform(0.0, settle)  # drawn at every point, so the seeded kill times stay the same
            if finish_every and point % finish_every == finish_every - 1:
                p.stdin.close()
                rc = p.wait(timeout=120)
                self.assertEqual(rc, 0, f"point {point}: the recorder did not end cleanly: {p.stderr.read()}")
            else:
                time.sleep(delay)
                p.send_signal(signal.SIGKILL)
                p.wait()
            for pipe in (p.stdin, p.stderr):
                try:
                    pipe.close()
                except (BrokenPipeError, ValueError):
                    pass
            if not os.path.exists(out):
                continue
            info = run("info", out)
            if info.returncode != 0:  # keep the file for the post-mortem
                import shutil
                shutil.copy(out, "/tmp/graspml-kill-point-%d.h5" % point)
            self.assertEqual(info.returncode, 0, f"kill point {point}: {info.stderr}")
            with h5py.File(out, "r") as f:
                k = int(f.attrs["sequence_count"])
                ids = [x.decode() for x in f["sequences/id"][:k]]
            self.assertEqual(ids[:len(committed)], committed, f"kill point {point}: earlier grasps changed")
            committed = ids
        return out, committed

    def test_bridge_recorder_sigkill(self):
        points = KILL_POINTS
        seqs = [sequence(i) for i in range(points * 4 + 10)]

        def feed(p, start, rnd):
            p.stdin.write("".join(bridge_lines(s) for s in seqs[start:start + rnd.randint(1, 5)]))
            p.stdin.flush()

        out, committed = self.kill_loop(
            points, lambda o: [BIN, "record", "--hand", "jsonl:-", "--bridge-hand", "wrt102", "-q", "-o", o],
            feed, 0.4, finish_every=10)
        self.assertGreater(len(committed), 0)
        check_intact(self, out, {int(s["id"][1:]): s for s in seqs})

    def test_simulated_recorder_sigkill(self):
        points = int(os.environ.get("GRASPML_SIM_KILL_POINTS", "12"))

        def feed(p, start, rnd):
            p.stdin.close()

        out, committed = self.kill_loop(
            points, lambda o: [BIN, "record", "--hand", "sim:pjg", "--object", "box", "--n", "400", "--seed", "3",
                               "--threads", "1", "-q", "-o", o], feed, 2.5)
        # Grasp i depends only on the seed and i, so a recording continued
        # after each kill equals an uninterrupted one, grasp by grasp.
        if committed:
            ref = self.path("ref.h5")
            run("record", "--hand", "sim:pjg", "--object", "box", "--n", str(len(committed)), "--seed", "3",
                "--threads", "1", "-q", "-o", ref, check=0)
            with h5py.File(out, "r") as a, h5py.File(ref, "r") as b:
                n = len(committed)
                self.assertEqual([x.decode() for x in a["sequences/id"][:n]], [x.decode() for x in b["sequences/id"][:n]])
                na = int(a["sequences/offset"][n - 1] + a["sequences/length"][n - 1])
                np.testing.assert_array_equal(a["samples/tactile/left"][:na], b["samples/tactile/left"][:na])


class BridgeConnectionCut(CliTest):
    """The bridge's TCP connection cut in the middle of a grasp, by a clean
    close (FIN: the driver process ended) and by a reset (RST: a crashed host
    or cable pulled): the recorder ends with a clear error naming the cut
    grasp, every finished grasp is intact, and a new session appends to the
    same file."""

    def session(self, out, seqs, partial, reset, append=False):
        import socket
        import struct
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        cmd = [BIN, "record", "--hand", f"jsonl:tcp://127.0.0.1:{port}", "--bridge-hand", "wrt102", "-q", "-o", out]
        proc = subprocess.Popen(cmd + (["--append"] if append else []), stderr=subprocess.PIPE,
                                stdout=subprocess.DEVNULL, text=True)
        deadline = time.time() + 30
        while True:
            try:
                c = socket.create_connection(("127.0.0.1", port), timeout=5)
                break
            except OSError:
                if time.time() > deadline or proc.poll() is not None:
                    proc.kill()
                    self.fail("recorder did not listen: " + proc.communicate()[1])
                time.sleep(0.05)
        data = "".join(bridge_lines(q) for q in seqs)
        if partial is not None:  # the begin line and the first half of the samples of one more grasp
            data += "".join(bridge_lines(partial).splitlines(True)[: 1 + len(partial["samples"]) // 2])
        c.sendall(data.encode())
        time.sleep(0.3)  # let the recorder read it all before the cut
        if reset:
            c.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        c.close()
        _, err = proc.communicate(timeout=60)
        return proc.returncode, err

    def check_file(self, out, seqs):
        self.assertEqual(run("info", out).returncode, 0)
        with h5py.File(out, "r") as f:
            k = int(f.attrs["sequence_count"])
            self.assertEqual([x.decode() for x in f["sequences/id"][:k]], [q["id"] for q in seqs])
        check_intact(self, out, {int(q["id"][1:]): q for q in seqs})

    def test_clean_close_mid_grasp(self):
        out = self.path("cut.h5")
        seqs = [sequence(i) for i in range(4)]
        code, err = self.session(out, seqs[:3], seqs[3], reset=False)
        self.assertEqual(code, 1, err)
        self.assertRegex(err, r"tcp://127\.0\.0\.1:\d+:\d+: stream ended inside grasp 's3' after 6 samples "
                              r"\(connection closed mid-grasp\?\); that grasp is discarded")
        self.check_file(out, seqs[:3])
        # The driver reconnects and sends the lost grasp again: appended after the others.
        code, err = self.session(out, seqs[3:], None, reset=False, append=True)
        self.assertEqual(code, 0, err)
        self.check_file(out, seqs)
        self.assertNoLeftovers()

    def test_reset_mid_grasp(self):
        out = self.path("rst.h5")
        seqs = [sequence(i) for i in range(3)]
        code, err = self.session(out, seqs[:2], seqs[2], reset=True)
        self.assertEqual(code, 1, err)
        # A reset seen as an error from read(), or (if the data was read first) as the end of the stream.
        self.assertRegex(err, r"Connection reset by peer \(a grasp in progress is discarded; finished grasps are in "
                              r"the file\)|stream ended inside grasp 's2'")
        self.check_file(out, seqs[:2])
        self.assertNoLeftovers()

    def test_cut_before_the_first_grasp_finishes_leaves_no_file(self):
        out = self.path("none.h5")
        code, err = self.session(out, [], sequence(0), reset=False)
        self.assertEqual(code, 1, err)
        self.assertIn("stream ended inside grasp 's0'", err)
        self.assertFalse(os.path.exists(out))
        self.assertNoLeftovers()


def limit_file_size(nbytes):
    def pre():
        # Writes past the limit fail with EFBIG instead of killing the process.
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return pre


class DiskFull(CliTest):
    def jsonl(self, n, start=0):
        p = self.path(f"in{start}.jsonl")
        with open(p, "w") as f:
            for i in range(start, start + n):
                f.write(json.dumps(sequence(i, T=40)) + "\n")
        return p

    def test_new_file_on_full_disk(self):
        src = self.jsonl(200)
        p = subprocess.run([BIN, "ingest", src, "--hand", "wrt102", "--deflate", "0", "-o", self.path("big.h5")],
                           capture_output=True, text=True, preexec_fn=limit_file_size(2_000_000))
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertRegex(p.stderr, r"big\.h5.*(disk full|write failed|cannot)")
        self.assertNoLeftovers("big.h5")

    def test_append_on_full_disk_keeps_earlier_sequences(self):
        out = self.path("rec.h5")
        run("ingest", self.jsonl(5), "--hand", "wrt102", "--append", "-o", out, check=0)
        size = os.path.getsize(out)
        seqs = [sequence(i, T=40) for i in range(400)]
        p = subprocess.run([BIN, "ingest", self.jsonl(300, start=5), "--hand", "wrt102", "--deflate", "0",
                            "--append", "-o", out], capture_output=True, text=True,
                           preexec_fn=limit_file_size(size + 600_000))
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertRegex(p.stderr, r"rec\.h5.*(disk full|write failed|cannot)")
        ids = check_intact(self, out, seqs)
        self.assertEqual(ids[:5], [f"s{i}" for i in range(5)])
        self.assertEqual(run("info", out).returncode, 0)
        # and appending works again once there is room
        run("ingest", self.jsonl(2, start=390), "--hand", "wrt102", "--append", "-o", out, check=0)
        ids2 = check_intact(self, out, seqs)
        self.assertEqual(ids2[-2:], ["s390", "s391"])



class CorruptHdf5(CliTest):
    """Files on which Debian's libhdf5 1.10.8 itself crashes or loops forever
    (found by the byte-level fuzz targets). grasp-ml parses an HDF5 file's
    structure in a child process first (data/hdf5_preflight.hpp), so each is a
    clear error naming the file, exit 1, and nothing is written or changed."""
    SEGV = os.path.join(FIXTURES, "data", "corrupt-hdf5", "grasps-segv-in-H5HG_read.h5")
    LOOP = os.path.join(FIXTURES, "data", "corrupt-hdf5", "features-loop-in-H5C_protect.h5")

    def test_crash_in_libhdf5_is_a_data_error(self):
        self.assertFails(["info", self.SEGV], 1, re.escape(self.SEGV) + r": corrupt HDF5 file: libhdf5 crashed \(SIGSEGV")
        with open(self.SEGV, "rb") as f:
            p = run("info", "-", input=f.read())
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn(b"libhdf5 crashed", p.stderr)

    def test_no_output_and_no_change_to_the_file(self):
        bad = self.path("bad.h5")
        shutil.copyfile(self.SEGV, bad)
        with open(bad, "rb") as f:
            before = f.read()
        self.assertFails(["extract", bad, "-f", "moments", "-o", self.path("out.h5")], 1, "libhdf5 crashed")
        self.assertNoLeftovers("out.h5")
        src = os.path.join(SRC, "data", "example_wrt102.jsonl")
        self.assertFails(["ingest", src, "--hand", "wrt102", "-o", bad, "--append"], 1,
                         re.escape(bad) + ": corrupt HDF5 file")
        with open(bad, "rb") as f:
            self.assertEqual(f.read(), before, "a refused append must not touch the file")

    def test_endless_loop_in_libhdf5_times_out(self):
        t0 = time.monotonic()
        p = run("info", self.LOOP, env={"GRASPML_HDF5_PREFLIGHT_TIMEOUT": "2"})
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("did not finish parsing its structure within 2 s", p.stderr)
        self.assertLess(time.monotonic() - t0, 30)
        p = run("train", self.LOOP, "-c", "knn", "-o", self.path("m.gmb"), env={"GRASPML_HDF5_PREFLIGHT_TIMEOUT": "2"})
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("did not finish parsing", p.stderr)
        self.assertNoLeftovers("m.gmb")

if __name__ == "__main__":
    unittest.main()
