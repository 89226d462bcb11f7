"""End-to-end tests of `grasp-ml eval` and `grasp-ml eval merge` through the
real binary on the bundled example recording: the thesis-shaped tables,
grasps.h5 and features.h5 inputs, rates and intervals checked against
statsmodels, shard + merge under GNU parallel equal to an unsharded run byte
for byte, resume after SIGKILL, corrupt cache entries, and each bad input."""
import csv
import glob
import json
import os
import re
import signal
import subprocess
import sys
import time
import unittest

import h5py
from statsmodels.stats.proportion import proportion_confint

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, CONFIGS, SRC, CliTest, run  # noqa: E402

EXAMPLE = os.path.join(SRC, "data", "example_wrt102.jsonl")
FAST = ["--set", "adaboost.rounds=30"]


class EvalTest(CliTest):
    @classmethod
    def setUpClass(cls):
        import tempfile
        cls.shared = tempfile.mkdtemp(prefix="graspml-eval-cli-")
        cls.grasps = os.path.join(cls.shared, "example.h5")
        run("ingest", EXAMPLE, "--hand", "wrt102", "-o", cls.grasps, check=0)

    @classmethod
    def tearDownClass(cls):
        import shutil
        shutil.rmtree(cls.shared, ignore_errors=True)

    def files(self, folder):
        out = {}
        for name in ("results.json", "matrix.md", "matrix.csv", "summary.md", "confusion.md"):
            with open(os.path.join(folder, name), "rb") as f:
                out[name] = f.read()
        return out


class Matrix(EvalTest):
    def test_table_shape_rates_intervals_and_provenance(self):
        out = self.path("res")
        p = run("eval", self.grasps, "--names", "D9", "-f", "moments,histogram,rowcol", "-c", "svm,knn,adaboost",
                "-k", "5", "-o", out, *FAST, check=0)
        md = p.stdout
        self.assertIn("| Data, Feature | SVM | KNN | AdaBoost |", md)
        for row in ("D9, Moments", "D9, Histogram", "D9, R&C Sums"):
            self.assertRegex(md, r"\| " + re.escape(row) + r" \|( \*{0,2}\d+\.\d%\*{0,2} \[\d+\.\d, \d+\.\d\] \|){3}")
        with open(os.path.join(out, "matrix.md")) as f:
            self.assertEqual(f.read(), md)
        # Every CSV row: rate = correct / n, interval = statsmodels' Agresti-Coull.
        with open(os.path.join(out, "matrix.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), 9)
        for r in rows:
            self.assertEqual(r["status"], "ok")
            n, k = int(r["n"]), int(r["correct"])
            self.assertEqual(n, 26)  # 13 unstable + 13 of the 27 stable (balanced)
            self.assertAlmostEqual(float(r["rate"]), k / n, places=6)
            lo, hi = proportion_confint(k, n, alpha=0.05, method="agresti_coull")
            self.assertAlmostEqual(float(r["ci_low"]), lo, places=6)
            self.assertAlmostEqual(float(r["ci_high"]), hi, places=6)
            tn, fp, fn, tp = (int(r[c]) for c in ("unstable_as_unstable", "unstable_as_stable", "stable_as_unstable",
                                                  "stable_as_stable"))
            self.assertEqual(tn + fp, 13)
            self.assertEqual(fn + tp, 13)
            self.assertEqual(tn + tp, k)
        with open(os.path.join(out, "results.json")) as f:
            res = json.load(f)
        self.assertEqual(res["format"], "grasp-ml/eval-results")
        prov = res["provenance"]
        self.assertEqual(prov["seed"], 1)
        self.assertRegex(prov["tool_version"], r"^\d+\.\d+")
        self.assertRegex(prov["data"][0]["hash"], r"^fnv1a64:[0-9a-f]{16}$")
        self.assertEqual(prov["config"]["folds"], 5)
        self.assertEqual(prov["config"]["classifier_params"]["adaboost"]["rounds"], 30)
        self.assertEqual(prov["config"]["classifier_params"]["svm"]["C"], 0.4)  # Table 4.2 default
        with open(os.path.join(out, "summary.md")) as f:
            summary = f.read()
        self.assertRegex(summary, r"\| D9 \| 26 \| \d+\.\d% \| (SVM|KNN|AdaBoost)\+")
        # Same seed, same everything; another seed gives other folds.
        out2 = self.path("res2")
        run("eval", self.grasps, "--names", "D9", "-f", "moments,histogram,rowcol", "-c", "svm,knn,adaboost", "-k", "5",
            "-o", out2, "--no-cache", *FAST, check=0)
        self.assertEqual(self.files(out), self.files(out2))

    def test_features_h5_input_gives_the_same_cells(self):
        feats = self.path("f.h5")
        run("extract", self.grasps, "--features", "moments,partition", "-o", feats, check=0)
        a, b = self.path("a"), self.path("b")
        common = ["--names", "D", "-f", "all", "-c", "knn", "-k", "4", "-q", *FAST]
        run("eval", feats, "-o", a, *common, check=0)
        run("eval", self.grasps, "-f", "moments,partition", "-o", b, *common[:2], "-c", "knn", "-k", "4", "-q", *FAST,
            check=0)
        with open(os.path.join(a, "matrix.csv")) as f1, open(os.path.join(b, "matrix.csv")) as f2:
            self.assertEqual(f1.read(), f2.read())

    def test_histograms_are_pngs(self):
        out = self.path("h")
        run("eval", self.grasps, "-f", "moments", "-c", "svm,knn", "-k", "5", "-o", out, "--histograms", "-q", check=0)
        pngs = glob.glob(os.path.join(out, "histograms", "*.png"))
        self.assertEqual(len(pngs), 1, pngs)  # svm only (configs/eval.json histogram.classifiers)
        with open(pngs[0], "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def test_leave_one_object_out_and_train_test(self):
        p = run("eval", self.grasps, "--protocol", "loo", "--group", "object", "-f", "moments", "-c", "knn", check=0)
        self.assertIn("example [unknown object=box], Moments", p.stdout)
        self.assertIn("example [unknown object=cylinder], Moments", p.stdout)
        p = run("eval", self.grasps, "--protocol", "train-test", "--group", "object", "--train-on", "cylinder", "-f",
                "moments", "-c", "knn", "--plan", check=0)
        plan = json.loads(p.stdout)
        self.assertEqual(len(plan["units"]), 1)
        self.assertEqual(plan["units"][0]["folds"], [{"train": 20, "test": 6}])  # balanced 10+10 / 3+3


class Shards(EvalTest):
    ARGS = ["-f", "moments,histogram,partition", "-c", "knn,adaboost", "-k", "5", *FAST]

    def test_gnu_parallel_shards_merge_to_the_unsharded_run(self):
        full = self.path("full")
        run("eval", self.grasps, "-o", full, "-q", *self.ARGS, check=0)
        shards = self.path("shards")
        env = dict(os.environ, GRASPML_CONFIG_DIR=CONFIGS)
        cmd = ["parallel", "--halt", "now,fail=1", BIN, "eval", self.grasps, "-o", shards, "--shard", "{}/4",
               "--threads", "1", "-q", *self.ARGS, ":::", "1", "2", "3", "4"]
        p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        self.assertEqual(p.returncode, 0, p.stderr)
        files = sorted(glob.glob(os.path.join(shards, "shard-*-of-4.json")))
        self.assertEqual(len(files), 4)
        merged = self.path("merged")
        run("eval", "merge", *files, "-o", merged, "-q", check=0)
        self.assertEqual(self.files(full), self.files(merged))
        # A missing shard is named; nothing is written.
        p = self.assertFails(["eval", "merge", files[0], files[1], files[3], "-o", self.path("m2")], 1,
                             r"cells are missing \(shards 3/4 not given\)")
        self.assertFalse(os.path.exists(os.path.join(self.path("m2"), "matrix.md")))

    def test_resume_after_kill_recomputes_only_missing_cells(self):
        out = self.path("run")
        feats = "raw,pca,moments,histogram,partition,rowcol"
        args = [BIN, "eval", self.grasps, "-o", out, "--threads", "1", "-f", feats, "-c", "knn,adaboost", "-k", "5",
                "--set", "adaboost.rounds=400"]
        env = dict(os.environ, GRASPML_CONFIG_DIR=CONFIGS)
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        cache = os.path.join(out, "cache")
        deadline = time.time() + 240
        while time.time() < deadline:
            done = [f for f in os.listdir(cache) if f.endswith(".json")] if os.path.isdir(cache) else []
            if len(done) >= 2 or proc.poll() is not None:
                break
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        done = sorted(f for f in os.listdir(cache) if f.endswith(".json"))
        self.assertGreaterEqual(len(done), 2)
        self.assertFalse(os.path.exists(os.path.join(out, "matrix.md")))
        stamps = {f: os.stat(os.path.join(cache, f)).st_mtime_ns for f in done}
        p = subprocess.run(args + ["--json"], capture_output=True, text=True, env=env, timeout=600)
        self.assertEqual(p.returncode, 0, p.stderr)
        rep = json.loads(p.stdout)
        self.assertEqual(rep["cells"], 12)
        self.assertEqual(rep["from_cache"], len(done))
        self.assertEqual(rep["computed"], 12 - len(done))
        for f, t in stamps.items():
            self.assertEqual(os.stat(os.path.join(cache, f)).st_mtime_ns, t, f + " was recomputed")
        # The resumed table equals an uninterrupted run.
        ref = self.path("ref")
        run("eval", self.grasps, "-o", ref, "-q", "--threads", "2", "-f", feats, "-c", "knn,adaboost", "-k", "5",
            "--set", "adaboost.rounds=400", check=0)
        self.assertEqual(self.files(out), self.files(ref))

    def test_corrupt_cache_entry_is_recomputed_with_a_warning(self):
        out = self.path("c")
        run("eval", self.grasps, "-o", out, "-q", *self.ARGS, check=0)
        before = self.files(out)
        entry = sorted(glob.glob(os.path.join(out, "cache", "*.json")))[3]
        with open(entry, "w") as f:
            f.write('{"format": "grasp-ml/eval-cell", "cell": ')
        p = run("eval", self.grasps, "-o", out, *self.ARGS, check=0)
        self.assertRegex(p.stderr, r"warning: cache entry .*" + re.escape(os.path.basename(entry)) +
                         r".*not valid JSON.*recomputing")
        self.assertRegex(p.stderr, r"5 from cache, 1 computed \(1 corrupt cache entries recomputed\)")
        self.assertEqual(self.files(out), before)


    def test_single_class_data_set_in_a_grid_is_a_row_of_dashes(self):
        import shutil
        import h5py
        one = self.path("one_class.h5")
        shutil.copy(self.grasps, one)
        with h5py.File(one, "r+") as f:
            f["sequences/label"][...] = 1  # every grasp stable: nothing to balance
        out = self.path("res")
        p = run("eval", self.grasps, one, "--names", "D1,D2", "-f", "moments", "-c", "knn", "-k", "5", "-o", out)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertRegex(p.stderr, r"D2: nothing to evaluate after balancing \(40 stable, 0 unstable\); its row is \"-\"")
        self.assertRegex(p.stdout, r"\| D1, Moments \| \d+\.\d%")
        self.assertIn("| D2, Moments | - |", p.stdout)
        with open(os.path.join(out, "results.json")) as f:
            cells = json.load(f)["cells"]
        self.assertEqual([c["status"] for c in cells], ["ok", "skipped"])
        # Alone it is an error: there is nothing to report.
        self.assertFails(["eval", one, "-f", "moments", "-c", "knn"], 1, r"nothing to evaluate after balancing")


class BadInput(EvalTest):
    def test_fewer_samples_of_a_class_than_folds(self):
        self.assertFails(["eval", self.grasps, "-f", "moments", "-c", "knn", "-k", "20", "-o", self.path("o")], 1,
                         r"example\.h5.*20-fold cross-validation needs at least 20 unstable samples, found 13")
        self.assertNoLeftovers()
        self.assertFalse(os.path.exists(os.path.join(self.path("o"), "matrix.md")))

    def test_unknown_group_column(self):
        self.assertFails(["eval", self.grasps, "--protocol", "loo", "--group", "objekt", "-f", "moments", "-c", "knn"],
                         1, r"example\.h5:/groups/objekt: no group column 'objekt' \(did you mean 'object'\?\); "
                            r"available: .*object")

    def test_train_test_from_other_hands_or_specs(self):
        train = self.path("train.h5")
        run("extract", self.grasps, "--features", "histogram", "-o", train, check=0)
        other_spec = self.path("spec.h5")
        run("extract", self.grasps, "--features", "histogram", "--set", "histogram.bins=20", "-o", other_spec, check=0)
        self.assertFails(["eval", train, "--protocol", "train-test", "--test", other_spec, "-c", "knn"], 1,
                         r"spec\.h5: feature spec differs from the training data .*train\.h5: 'histogram'")
        other_hand = self.path("hand.h5")
        run("extract", self.grasps, "--features", "histogram", "-o", other_hand, check=0)
        with h5py.File(other_hand, "r+") as f:
            hand = json.loads(f.attrs["hand_spec"])
            hand["name"] = "gripper2"
            hand["sensors"][0]["name"] = "pad_a"
            f.attrs["hand_spec"] = json.dumps(hand)
        self.assertFails(["eval", train, "--protocol", "train-test", "--test", other_hand, "-c", "knn"], 1,
                         r"hand\.h5: recorded with hand 'gripper2' but the training data .* with hand 'wrt102'")

    def test_usage_errors(self):
        self.assertFails(["eval", self.grasps, "--protocol", "kfould"], 2, r"did you mean 'kfold'")
        self.assertFails(["eval", self.grasps, "--shard", "3/2", "-o", self.path("s")], 2, r"--shard 3/2: need 1 <= K <= N")
        self.assertFails(["eval", self.grasps, "-c", "svn"], 2, r"svn")
        self.assertFails(["eval", self.grasps, "--protocol", "curve"], 2, r"--sizes")
        self.assertFails(["eval"], 2, r"no data")
        self.assertFails(["eval", self.path("missing.h5")], 1, r"missing\.h5")


if __name__ == "__main__":
    unittest.main()
