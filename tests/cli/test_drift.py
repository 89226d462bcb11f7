"""grasp-ml drift and the drift compensations end to end (issue #14): drift
statistics on identical and drifted sessions, cross-session eval with and
without compensation against the same-session Agresti-Coull interval, labels
never used by a compensation, bundles that carry and reapply it in predict and
stream. Synthetic sessions: every grasp starts before contact; stable grasps
press with a broad pad contact, unstable ones with a narrow fingertip contact,
at a random force; session s2's sensor reads 0.5 x + 150 (gain and offset)."""
import csv
import io
import json
import os
import sys
import tempfile
import shutil
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402


def make_session(n, seed, gain=1.0, offset=0.0, permute_labels=False):
    rng = np.random.default_rng(seed)
    labels = [bool(rng.random() < 0.5) for _ in range(n)]
    shown = list(labels)
    if permute_labels:
        shown = [not v for v in labels]
    lines = []
    for i in range(n):
        stable = labels[i]
        level = rng.uniform(600, 2400)
        T, contact = 16, 5
        rows = slice(2, 13) if stable else slice(0, 4)
        width = rng.uniform(0.9, 1.1, size=6)
        for t in range(T):
            tac = {}
            for s in ("left", "right"):
                v = np.zeros((14, 6))
                if t >= contact:
                    ramp = min(1.0, (t - contact + 1) / 4)
                    v[rows, :] = level * ramp * width
                    v[rows, :] += rng.normal(0, 20, size=v[rows, :].shape)
                v = np.clip(gain * np.clip(v, 0, None) + offset + rng.normal(0, 1.0, size=v.shape), 0, 4095)
                tac[s] = v.round(2).tolist()
            lines.append(json.dumps({"sequence": f"g{seed}-{i}", "time": round(0.01 * t, 3), "tactile": tac,
                                     "joints": [round(float(rng.uniform(0.02, 0.09)), 4)],
                                     "label": "stable" if shown[i] else "unstable", "object": "box"}))
    return "\n".join(lines) + "\n"


def load_json(path):
    with open(path) as f:
        return json.load(f)


def agresti_coull(x, n, z=1.959963984540054):
    nt = n + z * z
    p = (x + z * z / 2) / nt
    h = z * (p * (1 - p) / nt) ** 0.5
    return max(0.0, p - h), min(1.0, p + h)


class DriftTest(CliTest):
    @classmethod
    def setUpClass(cls):
        cls.shared = tempfile.mkdtemp(prefix="graspml-drift-")
        S = cls.shared

        def ingest(name, files):
            out = os.path.join(S, name + ".h5")
            run("ingest", *files, "--hand", "sim_pjg", "-o", out, "-q", check=0)
            return out

        def write(name, text):
            p = os.path.join(S, name)
            with open(p, "w") as f:
                f.write(text)
            return p

        cls.s1_jsonl = write("s1.jsonl", make_session(40, 1))
        cls.s2_jsonl = write("s2.jsonl", make_session(40, 2, gain=0.5, offset=150))
        # s2 again with every label flipped (the test labels permuted).
        os.makedirs(os.path.join(S, "perm"))
        cls.s2p_jsonl = write("perm/s2.jsonl", make_session(40, 2, gain=0.5, offset=150, permute_labels=True))
        # Session 1 re-read through a sensor with gain 0.5 and offset 150: same grasps.
        cls.s1d_jsonl = write("s1d.jsonl", make_session(40, 1, gain=0.5, offset=150))
        cls.s1 = ingest("s1", [cls.s1_jsonl])
        cls.s2 = ingest("s2", [cls.s2_jsonl])
        cls.s2p = ingest("s2p", [cls.s2p_jsonl])
        cls.s1d = ingest("s1d", [cls.s1d_jsonl])
        cls.both = ingest("both", [cls.s1_jsonl, cls.s2_jsonl])

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.shared, ignore_errors=True)

    # ------------------------------------------------------------ drift

    def test_identical_sessions_have_zero_drift(self):
        p = run("drift", self.s1, self.s1, "--json", check=0)
        r = json.loads(p.stdout)
        self.assertEqual(r["score"], 0.0)
        for s in r["sensors"]:
            self.assertEqual(s["significant_baseline"], 0)
            self.assertEqual(s["significant_contact"], 0)
            self.assertAlmostEqual(s["gain"], 1.0, places=9)
            self.assertTrue(all(t["ks_d"] == 0 for t in s["contact"]))

    def test_injected_gain_and_offset_are_detected(self):
        out = self.path("d")
        p = run("drift", self.s1, self.s1d, "-o", out, "--json", check=0)
        r = json.loads(p.stdout)
        self.assertGreater(r["score"], 0.5)
        for s in r["sensors"]:
            # Same grasps read through x -> 0.5 x + 150 (clipped at 0 before, noise 1 count).
            self.assertAlmostEqual(s["gain"], 0.5, delta=0.01)
            self.assertAlmostEqual(s["offset"], 150, delta=2)
            self.assertEqual(s["significant_baseline"], 84)
            self.assertGreater(s["significant_contact"], 20)
        for f in ("drift.json", "drift.md", "heatmap_left.png", "heatmap_right.png"):
            self.assertTrue(os.path.exists(os.path.join(out, f)), f)
        with open(os.path.join(out, "heatmap_left.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        with open(os.path.join(out, "drift.md")) as f:
            self.assertIn("Drift score", f.read())

    def test_sessions_within_one_file_and_errors(self):
        a = json.loads(run("drift", self.both, "--sessions", "s1,s2", "--json", check=0).stdout)
        self.assertEqual(a["a"]["name"], "s1")
        self.assertEqual(a["b"]["sequences"], 40)
        # Two sessions in the file: they are the default pair.
        b = json.loads(run("drift", self.both, "--json", check=0).stdout)
        self.assertEqual(a["score"], b["score"])
        self.assertFails(["drift", self.s1], 2, r"1 sessions .*--sessions")
        self.assertFails(["drift", self.both, "--sessions", "s1,s9"], 1, r"no sequences of session 's9'.*s1, s2")
        self.assertFails(["drift", self.both, "--sessions", "s1"], 2, r"exactly two")
        self.assertFails(["drift", self.s1, self.s2, "--set", "contact.threshold=-1"], 2, r"threshold")
        bad = self.write("x.txt", "not hdf5")
        self.assertFails(["drift", self.s1, bad, "-o", self.path("o")], 1, r"x\.txt")
        self.assertFalse(os.path.exists(self.path("o")))

    # ------------------------------------------------------------ eval

    def test_cross_session_eval_with_compensation_reaches_same_session_interval(self):
        same = self.path("same")
        run("eval", self.both, "--where", "session=s2", "-f", "moments", "-c", "svm", "--threads", "2",
            "--no-cache", "-o", same, "-q", check=0)
        cross = self.path("cross")
        p = run("eval", self.both, "--train-sessions", "s1", "--test-sessions", "s2", "--compensate",
                "none,baseline,baseline+robust,session", "-f", "moments", "-c", "svm", "--threads", "2",
                "--no-cache", "-o", cross, check=0)
        # The table shows the uncompensated row beside the compensated ones.
        for name in ("(none)", "(baseline)", "(baseline+robust)", "(session, transductive)"):
            self.assertIn(name, p.stdout)
        rs = load_json(os.path.join(same, "results.json"))
        rc = load_json(os.path.join(cross, "results.json"))

        def rates(r):
            return {c["unit"]: (c["correct"], c["n"]) for c in r["cells"] if c["classifier"] == "svm"}

        same_rate = list(rates(rs).values())[0]
        lo, hi = agresti_coull(*same_rate)
        cr = rates(rc)
        self.assertEqual(len(cr), 4, cr)
        best = max(c / n for c, n in cr.values())
        none = [v for k, v in cr.items() if "(none)" in k][0]
        self.assertGreaterEqual(best, lo, (same_rate, cr))
        # The drift hurts without compensation (well below the same-session interval here).
        self.assertLess(none[0] / none[1], lo, (same_rate, cr))

    def test_leave_one_session_out_and_usage_errors(self):
        p = run("eval", self.both, "--leave-one-session-out", "-f", "moments", "-c", "svm", "--threads", "2",
                "--no-cache", "--compensate", "baseline+robust", check=0)
        self.assertIn("unknown session=s1", p.stdout)
        self.assertIn("unknown session=s2", p.stdout)
        self.assertFails(["eval", self.both, "--train-sessions", "s1", "--leave-one-session-out"], 2, r"not both")
        self.assertFails(["eval", self.both, "--train-sessions", "s1", "--protocol", "kfold"], 2, r"conflicts")
        self.assertFails(["eval", self.both, "--compensate", "baselin"], 2, r"did you mean 'baseline'")
        self.assertFails(["eval", self.both, "--train-sessions", "s7", "-f", "moments", "-c", "svm"], 1,
                         r"session=s7.*s1, s2")
        self.assertFails(["eval", self.both, "--train-sessions", "s1,s2", "-f", "moments", "-c", "svm"], 1,
                         r"no session left to test on")
        self.assertFails(["eval", self.both, "--train-sessions", "s1", "--test-sessions", "s1"], 2,
                         r"both a training and a test value")

    def test_eval_predictions_ignore_test_labels(self):
        # Same features, test labels flipped: the predictions of every row are unchanged
        # (balance none, so the evaluated test rows are the same too).
        both_p = self.path("both_p.h5")
        run("ingest", self.s1_jsonl, self.s2p_jsonl, "--hand", "sim_pjg", "-o", both_p, "-q", check=0)
        preds = []
        for data in (self.both, both_p):
            out = self.path("e" + str(len(preds)))
            run("eval", data, "--train-sessions", "s1", "--test-sessions", "s2", "--compensate",
                "baseline+robust,session", "-f", "moments", "-c", "svm", "--set", "balance=none", "--threads", "2",
                "--names", "d",
                "--no-cache", "-o", out, "-q", check=0)
            r = load_json(os.path.join(out, "results.json"))
            preds.append([(c["unit"], c["pred"]) for c in r["cells"]])
        self.assertEqual(preds[0], preds[1])

    # ------------------------------------------------------------ bundles

    def spec(self, comp, samples="last"):
        return self.write("spec_%s_%s.json" % ("_".join(sorted(comp)), samples), json.dumps(
            {"representations": ["moments"], "joints": True, "samples": samples, "compensation": comp}))

    def predict(self, model, data, *extra):
        p = run("predict", data, "--model", model, *extra, check=0)
        return list(csv.DictReader(io.StringIO(p.stdout)))

    def test_bundle_carries_baseline_compensation_into_predict_and_stream(self):
        spec = self.spec({"baseline": True, "normalise": "hand"}, "all")
        model = self.path("m.gmb")
        run("train", self.s1, "--features", spec, "-c", "svm", "-o", model, "-q", check=0)
        b = load_json(model)
        self.assertTrue(b["extraction"]["compensation"]["baseline"])
        self.assertEqual(b["extraction"]["compensation"]["normalise"], "hand")
        # predict on raw grasps reapplies it: same as on features extracted with the model's spec.
        feats = self.path("f.h5")
        run("extract", self.s2, "--spec", spec, "-o", feats, "-q", check=0)
        a = self.predict(model, self.s2, "--all-samples")
        f = self.predict(model, feats, "--all-samples")
        self.assertEqual(a, f)
        # Permuted test labels: the same predictions.
        ap = self.predict(model, self.s2p, "--all-samples")
        self.assertEqual([(r["label"], r["probability"]) for r in a], [(r["label"], r["probability"]) for r in ap])
        # Features extracted without the compensation are refused.
        plain = self.path("plain.h5")
        run("extract", self.s2, "-f", "moments", "--set", "samples.mode=all", "-o", plain, "-q", check=0)
        self.assertFails(["predict", plain, "--model", model], 1, r"compensation 'none'.*'baseline\+robust'")
        # stream applies the baseline on-line: per-sample probabilities equal predict's.
        p = run("stream", "--model", model, "--replay", self.s2, check=0)
        recs = [json.loads(l) for l in p.stdout.splitlines() if l.strip()]
        samples = [r for r in recs if "event" not in r]
        self.assertEqual(len(samples), len(a))
        want = {(r["sequence_id"], int(r["time_index"])): float(r["probability"]) for r in a}
        for s in samples:
            self.assertAlmostEqual(s["probability"], want[(s["sequence"], s["t"])], places=6, msg=s)

    def test_transductive_session_standardisation_in_train_predict_and_stream(self):
        spec = self.spec({"session_standardize": True})
        model = self.path("ms.gmb")
        run("train", self.s1, "--features", spec, "-c", "svm", "-o", model, "-q", check=0)
        b = load_json(model)
        st = b["training"]["compensation"]["session_standardizer"]
        self.assertTrue(st["transductive"])
        self.assertIn("s1", st["sessions"])
        p = run("predict", self.s2, "--model", model, "--json", check=0)
        j = json.loads(p.stdout)
        self.assertEqual(j["transductive"]["fitted_on_sessions"], ["s2"])
        pp = json.loads(run("predict", self.s2p, "--model", model, "--json", check=0).stdout)
        self.assertEqual([(r["label"], r["probability"]) for r in j["predictions"]],
                         [(r["label"], r["probability"]) for r in pp["predictions"]])
        self.assertFails(["stream", "--model", model, "--replay", self.s2], 2, r"transductive")


if __name__ == "__main__":
    unittest.main()
