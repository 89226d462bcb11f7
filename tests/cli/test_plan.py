"""grasp-ml plan run / plan bench through the real binary (thesis chapter 5)."""
import csv
import json
import os
import unittest

from clitest import CliTest, run

FAST = ["--particles", "300", "--set", "planner.pso.iterations=8", "--set", "planner.metropolis.iterations=20"]


class PlanRun(CliTest):
    def test_fig55_run_prints_grasps_and_writes_particles(self):
        out = self.path("fig55")
        p = run("plan", "run", "--object", "rect6x2", "--true-pose", "0,-0.3,-15", "--seed", "3",
                "--inference", "particle_filter", "--optimizer", "particles", "-o", out, *FAST, check=0)
        lines = [l for l in p.stdout.splitlines() if l.startswith("grasp ")]
        self.assertGreaterEqual(len(lines), 1)
        self.assertRegex(lines[0], r"^grasp 1: G = \(.*\)  P\(S\|G\) = [0-9.]+ \(planned [0-9.]+\)  "
                                   r"T\* = \(d1 [-0-9.e]+, d2 [-0-9.e]+\)  -> (un)?stable")
        self.assertRegex(p.stdout, r"stopped: ")
        files = sorted(os.listdir(out))
        self.assertIn("posterior_0.csv", files)
        self.assertIn("posterior_1.png", files)
        self.assertIn("posterior_panels.png", files)
        self.assertIn("run.json", files)
        with open(os.path.join(out, "posterior_1.csv")) as f:
            rows = list(csv.reader(f))
        self.assertEqual(rows[0], ["x", "y", "theta"])
        self.assertEqual(len(rows) - 1, 300)
        with open(os.path.join(out, "posterior_1.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        j = json.load(open(os.path.join(out, "run.json")))
        self.assertEqual(len(j["grasps"]), len(lines))
        self.assertFalse([f for f in files if ".tmp" in f])

    def test_json_is_deterministic_for_a_seed(self):
        args = ["plan", "run", "--true-pose", "0.1,-0.2,-10", "--seed", "11", "--json", "--grasps", "2",
                "--threshold", "2", *FAST]
        a = json.loads(run(*args, "--threads", "1", check=0).stdout)
        b = json.loads(run(*args, "--threads", "2", check=0).stdout)
        for g in a["grasps"] + b["grasps"]:
            g.pop("plan_seconds")
            g.pop("update_seconds")
        self.assertEqual(a["grasps"], b["grasps"])
        self.assertEqual(len(a["grasps"]), 2)

    def test_threshold_zero_stops_after_first_grasp(self):
        j = json.loads(run("plan", "run", "--true-pose", "0,0,0", "--threshold", "0", "--json", *FAST,
                           check=0).stdout)
        self.assertEqual(len(j["grasps"]), 1)
        self.assertTrue(j["reached_threshold"])

    def test_bad_input(self):
        self.assertFails(["plan", "run", "--object", "rect6x3", "--true-pose", "0,0,0"], 2,
                         r"unknown object 'rect6x3' \(did you mean 'rect6x2'\?\)")
        self.assertFails(["plan", "run"], 2, r"needs the true pose")
        self.assertFails(["plan", "run", "--true-pose", "0,0"], 2, r"three values")
        # The analytic model's d1, d2 are no joints of the simulated hand.
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--world", "sim:3f"], 2,
                         r"measurement 'd1' is not a joint of the simulated hand")
        self.assertFails(["plan", "run", "--world", "sim:3f"], 2, r"sim:3f places the object.*--true-pose")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--world", "jsonl:udp://1.2.3.4:5"], 2,
                         r"expected jsonl:- or jsonl:tcp://HOST:PORT")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--inference", "gibbs"], 2,
                         r"unknown inference method 'gibbs'")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--set", "planner.pso.particles=0"], 2,
                         r"planner\.pso\.particles' must be in \[1")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--set", "planner.partcles=3"], 2,
                         r"partcles")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "--object", self.path("none.gpm")], 1,
                         r"none\.gpm")
        self.assertFails(["plan", "run", "--true-pose", "0,0,0", "-o", self.path("no/such/dir")], 1,
                         r"does not exist")
        self.assertNoLeftovers()


class PlanBench(CliTest):
    def test_table_layout_and_comparison(self):
        md = self.path("t.md")
        csvp = self.path("t.csv")
        p = run("plan", "bench", "--runs", "6", "--grasps", "2", "--objects", "rect6x2,bar8x1", "--objective",
                "both", "-o", md, "--csv", csvp, *FAST, check=0)
        self.assertRegex(p.stdout, r"\| Grasp \| rect6x2 \| bar8x1 \|")
        self.assertRegex(p.stdout, r"\| 1 \| [01]\.\d\d \[[01]\.\d\d, [01]\.\d\d\] \|")
        self.assertIn("objective information", p.stdout)
        self.assertIn("Comparison of objectives", p.stdout)
        self.assertEqual(open(md).read(), p.stdout)
        rows = list(csv.DictReader(open(csvp)))
        self.assertEqual(len(rows), 2 * 2 * 2)
        for r in rows:
            self.assertEqual(r["trials"], "6")
            self.assertLessEqual(float(r["ci_low"]), float(r["fraction"]))
            self.assertGreaterEqual(float(r["ci_high"]), float(r["fraction"]))

    def test_json_and_bad_object(self):
        j = json.loads(run("plan", "bench", "--runs", "3", "--grasps", "1", "--objects", "rect4x2", "--json",
                           *FAST, check=0).stdout)
        self.assertEqual(j["series"][0]["grasps"][0]["trials"], 3)
        self.assertFails(["plan", "bench", "--objects", "nope", "--runs", "2"], 2, r"unknown object 'nope'")
        self.assertFails(["plan", "bench", "--runs", "0"], 2, r"runs")


if __name__ == "__main__":
    unittest.main()
