"""plan run / plan bench executing grasps in worlds other than the object
model, through the real binary: a scripted robot on a real 127.0.0.1 socket
(the JSON-Lines protocol of docs/bridge-protocol.md, "Planning"), the robot
over stdin/stdout, and the MuJoCo hand end to end (record a grid, gp fit,
plan run --world sim:3f)."""
import json
import os
import re
import socket
import subprocess
import threading
import unittest

from clitest import BIN, CONFIGS, CliTest, run

FAST = ["--particles", "200", "--set", "planner.pso.iterations=6", "--set", "planner.pso.particles=12",
        "--set", "planner.metropolis.iterations=10"]


def start(args):
    e = dict(os.environ)
    e.setdefault("GRASPML_CONFIG_DIR", CONFIGS)
    return subprocess.Popen([BIN, *map(str, args)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=e)


def listening_port(proc):
    """The port grasp-ml announces on stderr (it listens on port 0)."""
    for _ in range(50):
        line = proc.stderr.readline()
        m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        if m:
            return int(m.group(1))
    raise AssertionError("grasp-ml did not announce its port")


class ScriptedRobot:
    """Connects to the planner and answers each execute with `reply(request)`
    (a dict, a raw string, or None to hang up). Keeps every received line."""

    def __init__(self, port, reply, hello=None):
        self.received, self.reply, self.port = [], reply, port
        self.hello = hello if hello is not None else {"type": "hello", "version": 1, "robot": "scripted arm"}
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    def serve(self):
        with socket.create_connection(("127.0.0.1", self.port), timeout=60) as s:
            f = s.makefile("rw", newline="\n")
            for line in f:
                msg = json.loads(line)
                self.received.append(msg)
                if msg["type"] == "hello":
                    out = self.hello
                elif msg["type"] == "execute":
                    out = self.reply(msg)
                else:
                    continue
                if out is None:
                    return
                f.write((out if isinstance(out, str) else json.dumps(out)) + "\n")
                f.flush()


def rect_reply(msg):
    """A stand-in robot: measurements that depend on the grasp, stable when
    the grasp is near x = 0 (the analytic rect6x2's channels d1, d2)."""
    g = msg["grasp"]
    return {"type": "result", "version": 1, "id": msg["id"],
            "measurement": {"d1": 1.0 - 0.1 * g["y"], "d2": 1.0 + 0.1 * g["y"]},
            "stable": abs(g["x"]) < 0.5, "quality": 0.5}


class JsonlWorldCli(CliTest):
    def test_tcp_robot_executes_every_grasp_in_order(self):
        p = start(["plan", "run", "--object", "rect6x2", "--world", "jsonl:tcp://127.0.0.1:0", "--grasps", "3",
                   "--threshold", "2", "--seed", "4", "-o", self.path("out"), *FAST])
        robot = ScriptedRobot(listening_port(p), rect_reply)
        out, err = p.communicate(timeout=120)
        robot.thread.join(10)
        self.assertEqual(p.returncode, 0, err)
        types = [m["type"] for m in robot.received]
        self.assertEqual(types, ["hello", "execute", "execute", "execute", "bye"])
        self.assertEqual(robot.received[0]["channels"], ["d1", "d2"])
        self.assertEqual(robot.received[0]["version"], 1)
        self.assertEqual([m["id"] for m in robot.received[1:4]], [1, 2, 3])
        lines = [l for l in out.splitlines() if l.startswith("grasp ")]
        self.assertEqual(len(lines), 3)
        # What the planner prints is what the robot answered for that grasp.
        for l, req in zip(lines, robot.received[1:4]):
            r = rect_reply(req)
            self.assertIn("d1 %.4g" % r["measurement"]["d1"], l)
            self.assertIn("-> stable" if r["stable"] else "-> unstable", l)
        self.assertIn("plan: jsonl:tcp://127.0.0.1:0 (object model rect6x2)", out)
        j = json.load(open(os.path.join(self.path("out"), "run.json")))
        self.assertEqual(len(j["grasps"]), 3)

    def test_malformed_reply_names_the_line(self):
        p = start(["plan", "run", "--world", "jsonl:tcp://127.0.0.1:0", "--grasps", "2", *FAST])
        ScriptedRobot(listening_port(p), lambda m: {"type": "result", "version": 1, "id": m["id"],
                                                   "measurement": {"d1": 1.0}, "stable": True})
        _, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 1, err)
        self.assertRegex(err, r"tcp://127\.0\.0\.1:0:2: measurement channel 'd2' is missing")

    def test_wrong_version_and_cut_connection(self):
        p = start(["plan", "run", "--world", "jsonl:tcp://127.0.0.1:0", *FAST])
        ScriptedRobot(listening_port(p), rect_reply, hello={"type": "hello", "version": 2})
        _, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 1, err)
        self.assertRegex(err, r":1: protocol version 2 is not supported")

        p = start(["plan", "run", "--world", "jsonl:tcp://127.0.0.1:0", "--grasps", "3", "--threshold", "2", *FAST])
        n = {"k": 0}

        def once(m):
            n["k"] += 1
            return rect_reply(m) if n["k"] == 1 else None  # hang up during grasp 2
        ScriptedRobot(listening_port(p), once)
        out, err = p.communicate(timeout=120)
        self.assertEqual(p.returncode, 1, err)
        self.assertIn("grasp 1:", out)  # the first grasp was planned, executed and printed
        self.assertRegex(err, r"robot closed the connection while the planner was waiting for the result of grasp 2")

    def test_no_robot_times_out(self):
        self.assertFails(["plan", "run", "--world", "jsonl:tcp://127.0.0.1:0", "--set",
                          "world.jsonl.connect_timeout_s=0.3", *FAST], 1,
                         r"no robot connected within 0\.3.* s \(world\.jsonl\.connect_timeout_s\)")

    def test_stdin_stdout_robot(self):
        # Requests on stdout, replies on stdin; the report goes to stderr.
        replies = [{"type": "hello", "version": 1}] + [
            {"type": "result", "version": 1, "id": i, "measurement": [1.0, 1.0], "stable": False} for i in (1, 2)]
        p = run("plan", "run", "--world", "jsonl:-", "--grasps", "2", "--threshold", "2", *FAST,
                input="".join(json.dumps(r) + "\n" for r in replies), check=0)
        sent = [json.loads(l) for l in p.stdout.splitlines()]
        self.assertEqual([m["type"] for m in sent], ["hello", "execute", "execute", "bye"])
        self.assertEqual(len([l for l in p.stderr.splitlines() if l.startswith("grasp ")]), 2)
        p = run("plan", "run", "--world", "jsonl:-", *FAST, input=json.dumps(replies[0]) + "\n")
        self.assertEqual(p.returncode, 1)
        self.assertRegex(p.stderr, r"robot closed the connection .* result of grasp 1")


class SimWorldCli(CliTest):
    def test_record_fit_plan_in_mujoco(self):
        # Algorithm 5.1 end to end on the simulated hand: a small pose grid of
        # the cylinder, its GP model, and a plan run whose grasps MuJoCo executes.
        fast_sim = ["--set", "protocol.rotate_axes=[]"]
        grid = self.path("grid.h5")
        run("record", "-q", "--hand", "sim:3f", "--object", "cylinder", "--strategy", "grid", "--grid", "3x3x2",
            "--seed", "5", "--threads", "2", "-o", grid, *fast_sim,
            "--set", "strategies.grid.x=[-0.02,0.02]", "--set", "strategies.grid.z=[-0.02,0.02]",
            "--set", "strategies.grid.theta_deg=[-30,30]", check=0)
        model = self.path("cyl.gpm")
        run("gp", "fit", "--data", grid, "--inputs", "x,z,theta", "--outputs", "joints,stability",
            "--set", "stability_threshold=0.5", "-o", model, check=0)
        p = run("plan", "run", "--object", model, "--world", "sim:3f", "--sim-object", "cylinder",
                "--true-pose", "0.005,-0.005,5", "--grasps", "2", "--threshold", "2", "--seed", "2", "--json",
                "--set", "planner.init_sigma=[0.01,0.01,10]", "--set", "planner.search_margin=[0.002,0.002,2]",
                "--set", 'world.sim.set=["protocol.rotate_axes=[]"]', *FAST, check=0)
        j = json.loads(p.stdout)
        self.assertEqual(len(j["grasps"]), 2)
        g = j["grasps"][0]
        names = ["j0_rotation", "j1_f1_proximal", "j2_f1_distal", "j3_thumb_proximal", "j4_thumb_distal",
                 "j5_f3_proximal", "j6_f3_distal"]
        m = g["measurement"]
        vals = [m[k] for k in names] if isinstance(m, dict) else m
        self.assertEqual(len(vals), 7)
        # Joint angles of a real closing (rad): fingers moved, nothing blew up.
        self.assertTrue(all(abs(v) < 3.2 for v in vals), vals)
        self.assertGreater(max(abs(v) for v in vals[1:]), 0.05, vals)
        # The same seed executes the same grasps with the same physics.
        q = run("plan", "run", "--object", model, "--world", "sim:3f", "--sim-object", "cylinder",
                "--true-pose", "0.005,-0.005,5", "--grasps", "2", "--threshold", "2", "--seed", "2", "--json",
                "--set", "planner.init_sigma=[0.01,0.01,10]", "--set", "planner.search_margin=[0.002,0.002,2]",
                "--set", 'world.sim.set=["protocol.rotate_axes=[]"]', *FAST, "--threads", "1", check=0)
        k = json.loads(q.stdout)
        for r in k["grasps"] + j["grasps"]:
            r.pop("plan_seconds")
            r.pop("update_seconds")
        self.assertEqual(k["grasps"], j["grasps"])
        self.assertFails(["plan", "run", "--object", model, "--world", "sim:3f", "--sim-object", "cylindr",
                          "--true-pose", "0,0,0"], 2, r"cylindr")


if __name__ == "__main__":
    unittest.main()
