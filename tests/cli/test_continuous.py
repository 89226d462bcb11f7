"""grasp-ml eval --continuous: thesis 4.5.4 tables,
cross-data-set validation, the filter search, plots, model for the stream.

Data: WRT-102-like grasps (two 14x6 pads, one joint) written as JSON Lines
from a seeded numpy generator and ingested with the real binary. Each grasp
starts without contact; the pressure ramps to a plateau that is high for
stable and low for unstable grasps, so the first/last training of thesis 4.3
separates them and stable grasps can be decided before their end."""
import json
import os
import struct
import sys
import unittest
import zlib

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402


def make_grasps(n=24, seed=1, session="s1", shift=0.0, T0=40):
    """JSON Lines text of n grasps; `shift` moves every taxel (a drifted session)."""
    rng = np.random.default_rng(seed)
    lines = []
    for i in range(n):
        stable = i % 2 == 0
        T = T0 + (i % 5) * 4
        contact, plateau = T // 4, T // 2
        top = 2500.0 if stable else 500.0
        for t in range(T):
            if t >= plateau:
                p = top
            elif t >= contact:
                p = top * (t - contact + 1) / (plateau - contact + 1)
            else:
                p = 0.0
            tac = {}
            for s in ("left", "right"):
                v = np.zeros((14, 6))
                if p > 0:
                    v[3:11, 1:5] = p + shift + rng.normal(0, 40, size=(8, 4))
                tac[s] = np.clip(v, 0, 4095).round(1).tolist()
            lines.append(json.dumps({"sequence": f"{session}-g{i}", "time": round(0.01 * t, 4), "tactile": tac,
                                     "joints": [round(60 - 30 * min(1.0, t / plateau), 3)],
                                     "label": "stable" if stable else "unstable", "object": "box"}))
    return "\n".join(lines) + "\n"


def ingest(test, name, text, session):
    src = test.write(name + ".jsonl", text)
    out = test.path(name + ".h5")
    run("ingest", src, "--hand", "wrt102", "--session", session, "-o", out, "-q", check=0)
    return out


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return struct.unpack(">II", head[16:24])


class ContinuousTest(CliTest):
    @classmethod
    def setUpClass(cls):
        import tempfile
        cls.shared = tempfile.mkdtemp(prefix="graspml-cont-")
        holder = CliTest()
        holder.tmp = cls.shared
        cls.d1 = ingest(holder, "d1", make_grasps(24, seed=1, session="s1"), "s1")
        cls.d2 = ingest(holder, "d2", make_grasps(20, seed=2, session="s2", shift=150.0), "s2")

    @classmethod
    def tearDownClass(cls):
        import shutil
        shutil.rmtree(cls.shared, ignore_errors=True)

    def test_cross_validation_tables(self):
        p = run("eval", "--continuous", self.d1, "--json", "-k", "4", "--threads", "2", check=0)
        r = json.loads(p.stdout)
        self.assertEqual(r["protocol"], "cross-validation")
        self.assertEqual(r["test_sequences"], 24)
        methods = {m["method"]: m for m in r["methods"]}
        self.assertEqual(set(methods), {"last", "none", "mean", "exponential"})
        for m in methods.values():
            c = m["confusion"]["counts"]
            self.assertEqual(sum(c["stable"].values()) + sum(c["unstable"].values()), 24)
            for row in m["confusion"]["rates"].values():
                self.assertAlmostEqual(sum(row), 1.0, places=9)  # row-normalised
        # Separable data: the filters decide every grasp right, stable ones before the end.
        for k in ("mean", "exponential", "last"):
            self.assertAlmostEqual(methods[k]["confusion"]["accuracy"], 1.0, msg=k)
        self.assertLess(methods["mean"]["mean_fraction_at_stable_decision"], 1.0)
        self.assertGreater(methods["mean"]["mean_fraction_at_stable_decision"], 0.25)  # not before contact
        self.assertEqual(methods["last"]["mean_fraction_at_stable_decision"], 1.0)
        # Default parameters from configs/temporal.json (Tables 4.12-4.13).
        self.assertEqual(r["parts"][0]["mean"]["window"], 25)
        self.assertAlmostEqual(r["parts"][0]["exponential"]["alpha"], 0.056)
        # Markdown output names the thesis tables.
        md = run("eval", "--continuous", self.d1, "-k", "4", check=0).stdout
        for t in ("Table 4.11", "Table 4.12", "Table 4.13", "Table 4.14", "Table 4.15"):
            self.assertIn(t, md)
        # The same seed gives the same result.
        self.assertEqual(json.loads(run("eval", "--continuous", self.d1, "--json", "-k", "4", "--threads", "1", check=0).stdout)["methods"],
                         r["methods"])

    def test_validation_on_another_data_set_and_session(self):
        r = json.loads(run("eval", "--continuous", self.d1, "--test", self.d2, "--json", check=0).stdout)
        self.assertEqual(r["protocol"], "validation")
        self.assertEqual(r["train_sequences"], 24)
        self.assertEqual(r["test_sequences"], 20)
        merged = self.path("both.h5")
        run("ingest", self.d1.replace(".h5", ".jsonl"), self.d2.replace(".h5", ".jsonl"), "--hand", "wrt102", "-o",
            merged, "-q", check=0)
        r2 = json.loads(run("eval", "--continuous", merged, "--train-sessions", "d1", "--test-sessions", "d2", "--json",
                            check=0).stdout)
        self.assertEqual(r2["train_sequences"], 24)
        self.assertEqual(r2["test_sequences"], 20)
        self.assertFails(["eval", "--continuous", merged, "--train-sessions", "d1", "--test-sessions", "nope"], 1,
                         r"no sequences in session 'nope'")
        # Cross-validation within one session of the merged file equals it on that session's own file.
        r3 = json.loads(run("eval", "--continuous", merged, "--where", "session=d2", "-k", "4", "--json", check=0).stdout)
        r4 = json.loads(run("eval", "--continuous", self.d2, "-k", "4", "--json", check=0).stdout)
        self.assertEqual(r3["test_sequences"], 20)
        self.assertEqual(r3["methods"], r4["methods"])
        self.assertFails(["eval", "--continuous", merged, "--where", "object=box"], 2, r"--where takes one session=NAME")

    def test_search_on_training_folds(self):
        r = json.loads(run("eval", "--continuous", self.d1, "--search", "-k", "3", "--json",
                           "--set", "evaluation.search.window=[5,15]", "--set", "evaluation.search.alpha=[0.05,0.2]",
                           "--set", "evaluation.search.threshold=[0.5,0.8]", "--set", "evaluation.search.inner_folds=2",
                           check=0).stdout)
        self.assertTrue(r["search"])
        self.assertEqual(len(r["parts"]), 3)
        for part in r["parts"]:
            self.assertIn(part["mean"]["window"], (5, 15))
            self.assertIn(part["exponential"]["alpha"], (0.05, 0.2))
            self.assertIn(part["mean"]["threshold"], (0.5, 0.8))
            self.assertGreaterEqual(part["mean"]["search_score"], 0.5)

    def test_plots_model_and_per_sample_csv(self):
        plots = self.path("plots")
        os.mkdir(plots)
        model = self.path("m.gmb")
        csv = self.path("samples.csv")
        r = json.loads(run("eval", "--continuous", self.d1, "-k", "3", "--json", "--plots", plots, "--plot-sequences", "s1-g0,s1-g1",
                           "--save-model", model, "--per-sample", csv, check=0).stdout)
        self.assertEqual(len(r["plots"]), 2)
        for p in r["plots"]:
            w, h = png_size(p)
            self.assertEqual(w, 900)
            self.assertEqual(h, 660)
        with open(model) as f:
            self.assertTrue(f.read(60).startswith('{"format": "grasp-ml/model"'))
        rows = open(csv).read().splitlines()
        self.assertEqual(rows[0], "sequence_id,truth,t,probability,label,mean,exponential")
        total = sum(40 + (i % 5) * 4 for i in range(24))
        self.assertEqual(len(rows) - 1, total)
        self.assertFails(["eval", "--continuous", self.d1, "--plots", plots, "--plot-sequences", "nope"], 1,
                         r"no test sequence with id 'nope'")
        self.assertNoLeftovers()

    def test_bad_input(self):
        self.assertFails(["eval", "--continuous", self.d1, "--set", "filters.mean.window=0"], 2, r"window must be >= 1")
        self.assertFails(["eval", "--continuous", self.d1, "--set", "filters.median.w=3"], 2, r"median")
        self.assertFails(["eval", "--continuous", self.d1, "-k", "1"], 2, r"-k|folds")
        self.assertFails(["eval", "--continuous", self.d1, "-k", "99"], 2, r"more than the 24 labelled sequences")
        self.assertFails(["eval", "--continuous", self.d1, "--train-sessions", "s1"], 2, r"go together")
        self.assertFails(["eval", "--continuous", self.d1, "-c", "forest"], 2, r"forest")
        self.assertFails(["eval", "--continuous", self.path("missing.h5")], 1, r"missing\.h5")
        self.assertFails(["eval", "--continuous", self.d1, "--save-model", self.path("no/dir/m.gmb")], 1, r"does not exist")
        # The grid-only and continuous-only options are refused in the other mode, by name.
        self.assertFails(["eval", "--continuous", self.d1, "--protocol", "loo"], 2, r"--protocol does not apply to eval --continuous")
        self.assertFails(["eval", self.d1, "--search"], 2, r"--search needs --continuous")
        self.assertFails(["eval", "--continuous", self.d1, self.d2], 2, r"exactly one grasps\.h5")
        self.assertFails(["eval", "--continuous", self.d1, "-c", "svm,knn"], 2, r"one classifier at a time")
        self.assertNoLeftovers()

    def test_output_folder(self):
        out = self.path("out")
        run("eval", "--continuous", self.d1, "-k", "3", "-o", out, "--plot-sequences", "s1-g0", "-q", check=0)
        r = json.load(open(os.path.join(out, "continuous.json")))
        self.assertEqual(len(r["plots"]), 1)
        self.assertTrue(os.path.isfile(os.path.join(out, "plots", os.path.basename(r["plots"][0]))))
        self.assertIn("Table 4.13", open(os.path.join(out, "continuous.md")).read())


if __name__ == "__main__":
    unittest.main()
