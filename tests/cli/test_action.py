"""grasp-ml action: validate / translate / run through the real binary
(thesis chapter 3). Malformed examples and their expected lines come from
tests/fixtures/action/make_fixtures.py."""
import json
import os
import unittest

from clitest import CONFIGS, FIXTURES, CliTest, run

ASM = os.path.join(CONFIGS, "actions", "pick_and_place.xml")
FIX = os.path.join(FIXTURES, "action")


def read(path):
    with open(path) as f:
        return f.read()


def load(path):
    return json.loads(read(path))


class Validate(CliTest):
    def test_figure_3_5_is_valid(self):
        p = run("action", "validate", ASM, check=0)
        self.assertIn("valid (9 states, 9 transitions, start 'approach')", p.stdout)
        j = json.loads(run("action", "validate", ASM, "--json", check=0).stdout)
        self.assertEqual(j["states"], 9)
        self.assertTrue(j["valid"])

    def test_each_error_case_names_file_and_line(self):
        with open(os.path.join(FIX, "expected_errors.json")) as f:
            expected = json.load(f)
        self.assertGreaterEqual(len(expected), 10)
        for name, e in expected.items():
            with self.subTest(name=name):
                path = os.path.join(FIX, name)
                p = self.assertFails(["action", "validate", path], 1, e["pattern"])
                self.assertIn(f"{path}:{e['line']}: ", p.stderr)
                self.assertEqual(p.stdout, "")

    def test_all_issues_listed(self):
        text = read(ASM).replace('type="transport"', 'type="carry"', 1).replace("<grasp_lost/>", "<grasp_gone/>", 1)
        path = self.write("two.xml", text)
        p = self.assertFails(["action", "validate", path], 1, r"unknown type 'carry'")
        self.assertRegex(p.stderr, r"two\.xml:\d+: unknown condition <grasp_gone>")

    def test_usage_and_io_errors(self):
        self.assertFails(["action", "validate"], 2, r"file is required")
        self.assertFails(["action", "validate", self.path("missing.xml")], 1, r"missing\.xml")
        self.assertFails(["action"], 2, r"subcommand")


class Translate(CliTest):
    def test_both_platforms(self):
        a = json.loads(run("action", "translate", ASM, "--platform", "sim:pjg", "--json", check=0).stdout)
        b = json.loads(run("action", "translate", ASM, "--platform", "sim:3f", "--json", check=0).stdout)
        self.assertAlmostEqual(a["grip_force"], 2 * 0.5 * 9.81 / 0.8)
        self.assertEqual([s["name"] for s in a["states"]], [s["name"] for s in b["states"]])
        self.assertEqual(len(a["fallbacks"]), 7)
        self.assertIn("grasp_object: hand_shape 'pinch_grasp' not available on sim:pjg: default grasp 'parallel_grasp'",
                      a["fallbacks"])
        self.assertEqual(b["fallbacks"], [])
        text = run("action", "translate", ASM, "--platform", "sim:pjg", check=0).stdout
        self.assertIn("fall-backs (7):", text)
        self.assertIn("grasp_object -> lift_object when all of:", text)

    def test_set_changes_the_translation(self):
        j = json.loads(run("action", "translate", ASM, "--platform", "kin:3f", "--json", "--set", "3f.grip_safety=4",
                           check=0).stdout)
        self.assertAlmostEqual(j["grip_force"], 4 * 0.5 * 9.81 / 0.8)

    def test_bad_platform(self):
        self.assertFails(["action", "translate", ASM, "--platform", "sim:5f"], 2, r"unknown platform 'sim:5f'")
        self.assertFails(["action", "translate", os.path.join(FIX, "bad_pose_count.xml"), "--platform", "sim:3f"], 1,
                         r"bad_pose_count\.xml:18: <pose> has 15 numbers")


class Run(CliTest):
    def check_png(self, path):
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def test_pick_and_place_on_both_platforms(self):
        for platform in ("kin:pjg", "kin:3f"):
            with self.subTest(platform=platform):
                log, png = self.path(platform[4:] + ".json"), self.path(platform[4:] + ".png")
                p = run("action", "run", ASM, "--platform", platform, "--log", log, "--plot", png, check=0)
                self.assertIn("outcome: success (success_end)", p.stdout)
                j = load(log)
                self.assertEqual([s["state"] for s in j["states"]],
                                 ["approach", "preshape_hand", "grasp_object", "lift_object", "put_object",
                                  "release_object", "move_from_object", "success_end"])
                tr = j["trace"]
                self.assertEqual(len(tr["time"]), len(tr["sensors"]["tactile_total_force"]))
                self.assertGreater(max(tr["sensors"]["tactile_total_force"]), 0.8 * j["grip_force"])
                self.check_png(png)
        self.assertNoLeftovers()

    def test_heavier_object_fails_during_transport(self):
        log, png = self.path("fail.json"), self.path("fail.png")
        p = self.assertFails(["action", "run", ASM, "--platform", "kin:pjg", "--object-mass", "1.5", "--log", log,
                              "--plot", png], 1, r"ended in failure state 'fail_end'")
        self.assertIn("lift_object", p.stdout)
        j = load(log)
        self.assertEqual(j["outcome"], "failure")
        self.assertEqual(j["actual_mass"], 1.5)
        self.assertEqual(j["declared_mass"], 0.5)
        self.assertEqual([s["state"] for s in j["states"]][-2:], ["lift_object", "fail_end"])
        self.assertEqual(j["states"][-2]["conditions"], ["grasp_lost"])
        self.check_png(png)
        # The same through --set, on the three-finger hand.
        p = run("action", "run", ASM, "--platform", "kin:3f", "--set", "kin_world.object_mass=1.5", "--json")
        self.assertEqual(p.returncode, 1)
        self.assertEqual(json.loads(p.stdout)["end_state"], "fail_end")

    def test_refusals_leave_no_files(self):
        log = self.path("x.json")
        self.assertFails(["action", "run", ASM, "--stability", "m.gmb", "--log", log], 2,
                         r"--stability: platform 'kin:pjg' has no taxel arrays")
        self.assertFails(["action", "run", ASM, "--object-mass", "-1", "--log", log], 2, r"positive")
        self.assertFails(["action", "run", ASM, "--log", os.path.join(self.tmp, "no", "x.json")], 1, r"x\.json")
        self.assertNoLeftovers("x.json")


if __name__ == "__main__":
    unittest.main()
