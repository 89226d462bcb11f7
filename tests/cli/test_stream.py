"""grasp-ml stream: the JSON-Lines protocol over stdin and loopback TCP,
malformed lines, grasp boundaries, end of input, replay of a grasps.h5 and
the bounded buffering policy for a slow consumer."""
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import unittest

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, CONFIGS, CliTest, run  # noqa: E402
from test_continuous import ingest, make_grasps  # noqa: E402


def env():
    e = dict(os.environ)
    e.setdefault("GRASPML_CONFIG_DIR", CONFIGS)
    return e


def parse_lines(text):
    return [json.loads(l) for l in text.splitlines() if l.strip()]


class StreamTest(CliTest):
    @classmethod
    def setUpClass(cls):
        cls.shared = tempfile.mkdtemp(prefix="graspml-stream-")
        holder = CliTest()
        holder.tmp = cls.shared
        cls.jsonl = make_grasps(8, seed=3, session="s1")
        cls.h5 = ingest(holder, "d", cls.jsonl, "s1")
        cls.model = os.path.join(cls.shared, "m.gmb")
        run("eval", "--continuous", cls.h5, "-k", "2", "--save-model", cls.model, check=0)
        # Sample lines only (strip metadata the stream does not need), grouped by sequence.
        cls.samples = {}
        for l in cls.jsonl.splitlines():
            j = json.loads(l)
            cls.samples.setdefault(j["sequence"], []).append(
                json.dumps({"sequence": j["sequence"], "time": j["time"], "tactile": j["tactile"], "joints": j["joints"]}))

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.shared, ignore_errors=True)

    def session_lines(self):
        g0, g1 = self.samples["s1-g0"], self.samples["s1-g1"]
        lines = ['{"event": "grasp_begin", "sequence": "s1-g0"}']
        lines += g0[:5]
        lines += ["{this is not json", '{"time": 1, "tactile": {"left": [1, 2]}, "joints": [1]}']  # lines 7, 8
        lines += g0[5:]
        lines += ['{"event": "grasp_end", "sequence": "s1-g0", "label": "stable"}']
        lines += g1  # no begin: the first sample begins s1-g1; end of input ends it
        return lines, len(g0), len(g1)

    def check_session(self, out, n0, n1):
        recs = parse_lines(out)
        samples = [r for r in recs if "event" not in r]
        self.assertEqual(len(samples), n0 + n1)
        events = [r for r in recs if "event" in r]
        self.assertEqual([e["event"] for e in events], ["grasp_begin", "grasp_end", "grasp_begin", "grasp_end"])
        self.assertEqual(events[1]["sequence"], "s1-g0")
        self.assertEqual(events[1]["decision"], "stable")   # stable grasp, decided before its end
        self.assertLess(events[1]["decided_at"], n0 - 1)
        self.assertEqual(events[1]["label"], "stable")
        self.assertEqual(events[3]["sequence"], "s1-g1")
        self.assertEqual(events[3]["reason"], "end of input")
        self.assertEqual(events[3]["decision"], "unstable")
        for r in samples:
            for k in ("sequence", "t", "time", "probability", "label", "filtered", "decision", "latency_us"):
                self.assertIn(k, r)
        g0 = [r for r in samples if r["sequence"] == "s1-g0"]
        self.assertEqual([r["t"] for r in g0], list(range(n0)))  # bad lines did not count
        # Exponential filter (stream default), eq. 4.3 with alpha = 0.056, y(0) = 0.
        y = 0.0
        for r in g0:
            y = (1 - 0.056) * y + 0.056 * r["label"]
            self.assertAlmostEqual(r["filtered"], y, places=7)
        g1 = [r for r in samples if r["sequence"] == "s1-g1"]
        self.assertAlmostEqual(g1[0]["filtered"], 0.056 * g1[0]["label"], places=9)  # reset at the grasp begin

    def test_stdin_session_with_malformed_lines(self):
        lines, n0, n1 = self.session_lines()
        p = run("stream", "--model", self.model, input="\n".join(lines) + "\n", check=0)
        self.check_session(p.stdout, n0, n1)
        self.assertRegex(p.stderr, r"stdin:7: not valid JSON")
        self.assertRegex(p.stderr, r"stdin:8: sensor 'left': 2 taxel values, expected 84")
        self.assertRegex(p.stderr, r"2 bad lines")

    def test_end_of_input_without_newline_and_empty_input(self):
        g = self.samples["s1-g2"]
        p = run("stream", "--model", self.model, input="\n".join(g), check=0)  # no final newline
        recs = parse_lines(p.stdout)
        self.assertEqual(len([r for r in recs if "event" not in r]), len(g))
        self.assertEqual(recs[-1]["event"], "grasp_end")
        p = run("stream", "--model", self.model, input="", check=0)
        self.assertEqual(p.stdout, "")

    def test_loopback_tcp_session(self):
        proc = subprocess.Popen([BIN, "stream", "--model", self.model, "--listen", "127.0.0.1:0", "--stats"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env())
        try:
            first = proc.stderr.readline()
            m = re.search(r"listening on 127\.0\.0\.1:(\d+)", first)
            self.assertIsNotNone(m, first)
            lines, n0, n1 = self.session_lines()
            with socket.create_connection(("127.0.0.1", int(m.group(1))), timeout=30) as s:
                got = []
                reader = threading.Thread(target=lambda: got.append(s.makefile("r").read()))
                reader.start()
                s.sendall(("\n".join(lines) + "\n").encode())
                s.shutdown(socket.SHUT_WR)  # end of input
                reader.join(60)
            out, err = proc.communicate(timeout=60)
            self.assertEqual(proc.returncode, 0, err)
            self.check_session(got[0], n0, n1)
            self.assertEqual(out, "")  # replies went back on the socket
            self.assertRegex(err, r"tcp 127\.0\.0\.1:\d+:7: not valid JSON")
            self.assertRegex(err, r"latency p50 [\d.]+ us, p99 [\d.]+ us")
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()

    def test_replay_of_a_recorded_file(self):
        p = run("stream", "--model", self.model, "--replay", self.h5, "--filter", "mean", check=0)
        recs = parse_lines(p.stdout)
        ends = [r for r in recs if r.get("event") == "grasp_end"]
        self.assertEqual(len(ends), 8)
        self.assertEqual(len([r for r in recs if "event" not in r]), sum(len(v) for v in self.samples.values()))
        for e in ends:
            self.assertEqual(e["decision"], e["label"], e)  # separable data
            self.assertEqual(e["reason"], "end of recorded sequence")
        self.assertEqual(recs[0]["filter"]["window"], 25)

    def test_slow_consumer_is_bounded(self):
        # Many samples into a consumer that does not read until the input is done.
        g = self.samples["s1-g0"]
        lines = []
        for k in range(30):
            lines.append(json.dumps({"event": "grasp_begin", "sequence": f"r{k}"}))
            lines += [l.replace('"s1-g0"', f'"r{k}"') for l in g]
        text = "\n".join(lines) + "\n"
        total = 30 * len(g)
        proc = subprocess.Popen([BIN, "stream", "--model", self.model, "--set", "stream.buffer_lines=16", "--stats"],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env())
        proc.stdin.write(text.encode())
        proc.stdin.close()
        proc.stdin = None  # communicate() must not flush it again
        time.sleep(2.0)  # the process keeps reading while nobody reads its output
        out, err = (b.decode() for b in proc.communicate(timeout=60))
        self.assertEqual(proc.returncode, 0, err)
        recs = parse_lines(out)
        dropped = sum(r["count"] for r in recs if r.get("event") == "dropped")
        samples = [r for r in recs if "event" not in r]
        self.assertGreater(dropped, 0)
        self.assertEqual(len(samples) + dropped, total)
        self.assertEqual(len([r for r in recs if r.get("event") == "grasp_end"]), 30)  # events never dropped
        self.assertRegex(err, rf"{dropped} output lines dropped")
        # Block policy: nothing is dropped.
        p = run("stream", "--model", self.model, "--set", "stream.buffer_lines=16", "--set", "stream.on_full=block",
                input=text, check=0)
        self.assertEqual(len([r for r in parse_lines(p.stdout) if "event" not in r]), total)

    def test_bad_options(self):
        self.assertFails(["stream", "--model", self.model, "--listen", "0.0.0.0:5000"], 2, r"only the loopback")
        self.assertFails(["stream", "--model", self.model, "--listen", "127.0.0.1:x"], 2, r"bad port")
        self.assertFails(["stream", "--model", self.model, "--filter", "median"], 2, r"unknown filter 'median'")
        self.assertFails(["stream", "--model", self.model, "--set", "stream.on_full=grow"], 2, r"on_full")
        self.assertFails(["stream", "--model", self.path("none.gmb")], 1, r"none\.gmb")
        self.assertFails(["stream", "--model", self.model, "--replay", self.h5, "--listen", "127.0.0.1:0"], 2,
                         r"give one input")


if __name__ == "__main__":
    unittest.main()
