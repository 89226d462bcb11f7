"""grasp-ml action run on the MuJoCo platforms sim:pjg and sim:3f (thesis 3.4):
the same pick_and_place.xml succeeds on both and really moves the object
(ground truth in the run log), an object heavier than declared is lost during
transport (3.4.2), runs are deterministic, and --stability uses a bundle
trained from `grasp-ml record --hand sim:pjg` data (and refuses one for
another hand)."""
import json
import os
import shutil
import tempfile
import unittest

from clitest import CONFIGS, CliTest, run

ASM = os.path.join(CONFIGS, "actions", "pick_and_place.xml")
ALL = ["approach", "preshape_hand", "grasp_object", "lift_object", "put_object", "release_object",
       "move_from_object", "success_end"]
GRIP = 2 * 0.5 * 9.81 / 0.8  # safety * declared weight * g / friction (3.2.2)


def load(path):
    with open(path) as f:
        return json.load(f)


class SimRun(CliTest):
    def check_png(self, path):
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def test_pick_and_place_on_both_platforms(self):
        for platform in ("sim:pjg", "sim:3f"):
            with self.subTest(platform=platform):
                log, png = self.path(platform[4:] + ".json"), self.path(platform[4:] + ".png")
                p = run("action", "run", ASM, "--platform", platform, "--log", log, "--plot", png, check=0)
                self.assertIn("outcome: success (success_end)", p.stdout)
                j = load(log)
                self.assertEqual([s["state"] for s in j["states"]], ALL)
                # The object stands on the place post at (0.2, -0.8), top 0.315 m.
                x, y, z = j["world"]["object_final_position"]
                self.assertAlmostEqual(x, 0.2, delta=0.01)
                self.assertAlmostEqual(y, -0.8, delta=0.01)
                self.assertAlmostEqual(z, 0.315, delta=0.003)
                self.assertEqual(j["world"]["simulation_faults"], 0)
                # While transporting, the taxels read the grip force from the declared weight.
                tr = j["trace"]
                lift = [f for f, s in zip(tr["sensors"]["tactile_total_force"], tr["state"]) if s == "lift_object"]
                self.assertGreater(len(lift), 100)
                mid = sorted(lift)[len(lift) // 2]
                self.assertAlmostEqual(mid, GRIP, delta=0.1 * GRIP)
                # Transport ends higher than it started: the object rose with the hand.
                h = [v for v, s in zip(tr["sensors"]["object_height"], tr["state"]) if s == "put_object"]
                self.assertGreater(min(h), 0.09)
                self.assertEqual(len(tr["sensors"]["tactile_image"][0]), 168 if platform == "sim:pjg" else 234)
                self.assertEqual("wrist_force" in tr["sensors"], platform == "sim:3f")
                self.check_png(png)
        self.assertNoLeftovers()

    def test_heavier_object_is_lost_during_transport(self):
        for platform in ("sim:pjg", "sim:3f"):
            with self.subTest(platform=platform):
                log, png = self.path("fail.json"), self.path("fail.png")
                p = self.assertFails(["action", "run", ASM, "--platform", platform, "--object-mass", "1.5",
                                      "--log", log, "--plot", png], 1, r"ended in failure state 'fail_end'")
                self.assertIn("lift_object", p.stdout)
                j = load(log)
                self.assertEqual(j["actual_mass"], 1.5)
                self.assertEqual(j["declared_mass"], 0.5)
                names = [s["state"] for s in j["states"]]
                self.assertEqual(names[-1], "fail_end")
                self.assertIn(names[-2], ("lift_object", "put_object"))  # the transport stage
                self.assertEqual(j["states"][-2]["conditions"], ["grasp_lost"])
                # It fell: never reached the place post.
                x, y, z = j["world"]["object_final_position"]
                self.assertGreater(y, -0.7)
                self.assertLess(z, 0.3)
                self.check_png(png)
        # At the declared mass the same run succeeds (the failure is the weight's).
        j = json.loads(run("action", "run", ASM, "--platform", "sim:pjg", "--object-mass", "0.5", "--json",
                           check=0).stdout)
        self.assertEqual(j["outcome"], "success")

    def test_deterministic(self):
        a = run("action", "run", ASM, "--platform", "sim:3f", "--json", check=0).stdout
        b = run("action", "run", ASM, "--platform", "sim:3f", "--json", check=0).stdout
        self.assertEqual(a, b)


class SimStability(CliTest):
    @classmethod
    def setUpClass(cls):
        cls.shared = tempfile.mkdtemp(prefix="graspml-actionsim-")
        g = os.path.join(cls.shared, "g.h5")
        # Without the +-90 deg rotations: labels from lift and hold (enough for a small model).
        run("record", "--hand", "sim:pjg", "--object", "cylinder", "--n", "12", "--seed", "1", "--threads", "2",
            "--set", "protocol.rotate_axes=[]", "-q", "-o", g, check=0)
        cls.oneshot = os.path.join(cls.shared, "m.gmb")
        run("train", g, "--features", "moments", "-c", "svm", "-o", cls.oneshot, "-q", check=0)
        cls.continuous = os.path.join(cls.shared, "c.gmb")
        run("eval", "--continuous", g, "-k", "2", "--save-model", cls.continuous, check=0)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.shared, ignore_errors=True)

    def test_trained_bundle_decides_grasp_stable(self):
        log = self.path("s.json")
        p = run("action", "run", ASM, "--platform", "sim:pjg", "--stability", self.oneshot, "--log", log, check=0)
        self.assertIn("outcome: success", p.stdout)
        j = load(log)
        self.assertEqual([s["state"] for s in j["states"]], ALL)
        st = j["stability"]
        self.assertEqual(st["sample_mode"], "last")
        self.assertIn("hand sim_pjg", st["model"])
        # One classification per control step (100 Hz, as recorded) from the grasp state's entry ...
        grasp = j["states"][2]
        self.assertAlmostEqual(st["time"][0], grasp["enter"], delta=0.011)
        self.assertEqual(len(st["time"]), len(set(st["time"])))
        # ... and the classifier said stable where grasp_object was left.
        k = min(range(len(st["time"])), key=lambda i: abs(st["time"][i] - grasp["leave"]))
        self.assertEqual(st["label"][k], 1)
        self.assertGreaterEqual(st["probability"][k], 0.5)
        t = run("action", "translate", ASM, "--platform", "sim:pjg", "--stability", self.oneshot, check=0).stdout
        self.assertIn('"rule":"classifier says stable at the end of closing"', t)
        self.assertIn("grasp_lost: the stability model was trained on the end of closing only", t)

    def test_continuous_bundle_detects_the_lost_grasp(self):
        t = json.loads(run("action", "translate", ASM, "--platform", "sim:pjg", "--stability", self.continuous,
                           "--json", check=0).stdout)
        lost = [c for tr in t["transitions"] for c in tr["conditions"] if c["condition"] == "grasp_lost"]
        self.assertTrue(lost and all("classifier" in c["rule"] for c in lost))
        log = self.path("c.json")
        self.assertFails(["action", "run", ASM, "--platform", "sim:pjg", "--stability", self.continuous,
                          "--object-mass", "1.5", "--log", log], 1, r"failure state 'fail_end'")
        j = load(log)
        self.assertEqual([s["state"] for s in j["states"]][-2:], ["lift_object", "fail_end"])
        # The classifier's last 10 labels were unstable (the rule of sim_pjg.sim.unstable_samples).
        self.assertEqual(j["stability"]["label"][-10:], [0] * 10)
        p = run("action", "run", ASM, "--platform", "sim:pjg", "--stability", self.continuous, check=0)
        self.assertIn("outcome: success", p.stdout)

    def test_bundle_of_another_hand_is_refused(self):
        log = self.path("x.json")
        self.assertFails(["action", "run", ASM, "--platform", "sim:3f", "--stability", self.oneshot, "--log", log], 1,
                         r"--stability .*m\.gmb \(platform sim:3f\).*'sim_3f'.*trained for hand 'sim_pjg'")
        self.assertFails(["action", "run", ASM, "--platform", "kin:pjg", "--stability", self.oneshot], 2,
                         r"no taxel arrays")
        self.assertFails(["action", "run", ASM, "--platform", "sim:pjg", "--stability", self.path("none.gmb")], 1,
                         r"none\.gmb")
        self.assertNoLeftovers("x.json")


if __name__ == "__main__":
    unittest.main()
