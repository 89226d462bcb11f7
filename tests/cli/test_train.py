"""grasp-ml train / predict / export end to end: every classifier trains and
predicts, -v prints svm-train's line, --set / --grid / --balance work, the
libsvm export agrees with Debian's own svm-scale + svm-predict -b 1, and every
bad input exits 1 with a message naming the cause and leaves no model file."""
import csv
import io
import json
import os
import shutil
import subprocess
import sys
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402
from features_data import hand_variant, write_grasps  # noqa: E402

CLASSIFIERS = ["svm", "adaboost", "knn", "gmm"]


def rewrite_features(src, dst, rows=None, X=None, label=None):
    """Copy a features.h5, keeping `rows` (index array) and replacing X / label."""
    shutil.copy(src, dst)
    with h5py.File(dst, "r+") as f:
        n = f["X"].shape[0]
        rows = np.arange(n) if rows is None else np.asarray(rows, dtype=int)
        per_row = ["X", "label", "sequence", "sequence_id", "time_index"] + ["groups/" + g for g in f["groups"]]
        for name in per_row:
            data = f[name][()][rows] if len(rows) else f[name][()][:0]
            if name == "X" and X is not None:
                data = X
            if name == "label" and label is not None:
                data = np.asarray(label, dtype=np.int8)
            dt = f[name].dtype
            del f[name]
            if h5py.check_string_dtype(dt) is not None:
                f.create_dataset(name, data=[s.decode() if isinstance(s, bytes) else s for s in data],
                                 dtype=h5py.string_dtype())
            else:
                f.create_dataset(name, data=np.asarray(data, dtype=dt))
        f.attrs["sample_count"] = np.int64(len(rows))


def load_json(path):
    with open(path) as f:
        return json.load(f)


def read_text(path):
    with open(path) as f:
        return f.read()


def read_features(path):
    with h5py.File(path, "r") as f:
        return f["X"][()], f["label"][()]


class TrainTest(CliTest):
    @classmethod
    def setUpClass(cls):
        # One shared data set: 60 sequences x 4 samples of the 2-pad test hand;
        # joint j0 is label + noise, so the classes are separable.
        cls.shared = CliTest("setUp")
        cls.shared.setUp()
        cls.grasps, _ = write_grasps(cls.shared, n=60, T=4, seed=3)
        cls.features = cls.shared.path("features.h5")
        run("extract", cls.grasps, "--features", "moments", "--samples", "all", "-o", cls.features, "-q", check=0)

    @classmethod
    def tearDownClass(cls):
        cls.shared.tearDown()

    def train(self, *args, out="model.gmb", check=0):
        p = run("train", self.features, *args, "-o", self.path(out), check=check)
        return self.path(out), p

    def predict_json(self, model, data=None, *args):
        p = run("predict", "--model", model, data or self.features, "--json", *args, check=0)
        return json.loads(p.stdout)

    # ------------------------------------------------------------ happy paths

    def test_every_classifier_trains_and_predicts(self):
        for c in CLASSIFIERS:
            with self.subTest(classifier=c):
                model, _ = self.train("-c", c, out=c + ".gmb")
                j = self.predict_json(model)
                self.assertEqual(j["classifier"], c)
                self.assertEqual(j["rows"], 60)  # one row per sequence (its final sample)
                self.assertGreaterEqual(j["accuracy"], 0.95, c)
                for r in j["predictions"]:
                    self.assertEqual(r["time_index"], 3)
                    self.assertTrue(0 <= r["probability"] <= 1)
                    self.assertEqual(r["label"], 1 if r["probability"] > 0.5 else 0)
                bundle = load_json((model))
                self.assertEqual(bundle["format"], "grasp-ml/model")
                self.assertEqual(bundle["format_version"], 1)
                self.assertEqual(bundle["hand"]["name"], "cli2")
                prov = bundle["provenance"]
                self.assertRegex(prov["training_data_hash"], r"^fnv1a64:[0-9a-f]{16}$")
                self.assertEqual(prov["samples_in_file"], 240)
                self.assertEqual(prov["label_counts"], {"stable": 120, "unstable": 120})
                self.assertEqual(prov["seed"], 1)
                for key in ("tool_version", "created", "samples_used", "label_counts_used"):
                    self.assertIn(key, prov)
                self.assertNoLeftovers()

    def test_csv_output_and_grasps_input_agree(self):
        model, _ = self.train("-c", "svm")
        a = list(csv.DictReader(io.StringIO(run("predict", "-m", model, self.features, check=0).stdout)))
        b = list(csv.DictReader(io.StringIO(run("predict", "-m", model, self.grasps, check=0).stdout)))
        self.assertEqual(list(a[0].keys()), ["sequence_id", "sequence", "time_index", "label", "probability", "true_label"])
        self.assertEqual(len(a), 60)
        self.assertEqual(a, b)  # features extracted from grasps.h5 with the bundle's spec
        allp = self.predict_json(model, None, "--all-samples")
        self.assertEqual(allp["rows"], 240)

    def test_training_is_deterministic_for_a_seed(self):
        for c in CLASSIFIERS:
            with self.subTest(classifier=c):
                a, _ = self.train("-c", c, "--seed", "5", out="a.gmb")
                b, _ = self.train("-c", c, "--seed", "5", out="b.gmb")
                ja, jb = load_json((a)), load_json((b))
                for j in (ja, jb):
                    del j["provenance"]["created"]
                    del j["provenance"]["training_data"]
                self.assertEqual(ja, jb)

    def test_cross_validation_prints_like_svm_train(self):
        p = run("train", self.features, "-c", "knn", "-v", "5", check=0)
        self.assertRegex(p.stdout, r"^Cross Validation Accuracy = \d+(\.\d+)?%\n$")
        acc = float(p.stdout.split("=")[1].strip().rstrip("%"))
        self.assertGreaterEqual(acc, 95)
        self.assertNoLeftovers()
        self.assertFalse([f for f in os.listdir(self.tmp) if f.endswith(".gmb")])

    def test_set_overrides_and_usage_errors(self):
        model, _ = self.train("-c", "svm", "--set", "svm.C=2", "--set", "svm.gamma=0.5")
        params = load_json((model))["classifier"]["params"]
        self.assertEqual(params["C"], 2)
        self.assertEqual(params["gamma"], 0.5)
        self.assertFails(["train", self.features, "-c", "svm", "--set", "svm.Cc=1", "-o", self.path("x.gmb")], 2,
                         r"svm\.C")
        self.assertFails(["train", self.features, "-c", "svm", "--set", "svm.C=-1", "-o", self.path("x.gmb")], 2,
                         r"svm\.C")
        self.assertFails(["train", self.features, "-c", "svn", "-o", self.path("x.gmb")], 2, r"did you mean 'svm'")
        self.assertFails(["train", self.features, "-c", "knn", "--grid", "-o", self.path("x.gmb")], 2, r"--grid")
        self.assertNoLeftovers("x.gmb")

    def test_grid_search_reports_cells_and_best(self):
        model, p = self.train("-c", "svm", "--grid", "--set", "svm.grid.log2c=[-1,3,2]",
                              "--set", "svm.grid.log2g=[-3,-7,-2]", "--set", "svm.grid.folds=3")
        lines = p.stdout.strip().splitlines()
        self.assertEqual(len(lines), 3 * 3 + 1)
        self.assertRegex(lines[0], r"^log2c=-1 log2g=-3 rate=[\d.]+$")
        best_c, best_g, best_rate = map(float, lines[-1].split())
        rates = [float(l.split("rate=")[1]) for l in lines[:-1]]
        self.assertEqual(best_rate, max(rates))
        params = load_json((model))["classifier"]["params"]
        self.assertAlmostEqual(params["C"], best_c)
        self.assertAlmostEqual(params["gamma"], best_g)

    def test_balance_modes(self):
        # 3:1 imbalance: subsample keeps 40 + 40, weight keeps all and weights 2 : 2/3.
        X, y = read_features(self.features)
        keep = np.concatenate([np.where(y == 0)[0], np.where(y == 1)[0][:40]])
        keep.sort()
        src = self.path("imb.h5")
        rewrite_features(self.features, src, rows=keep)
        for mode, used, weight in [("subsample", 80, [1, 1]), ("weight", 160, [160 / 240, 160 / 80]),
                                   ("none", 160, [1, 1])]:
            with self.subTest(mode=mode):
                p = run("train", src, "-c", "knn", "--balance", mode, "-o", self.path(mode + ".gmb"), check=0)
                b = load_json((self.path(mode + ".gmb")))
                self.assertEqual(b["provenance"]["samples_used"], used)
                self.assertEqual(b["training"]["balance"], mode)
                np.testing.assert_allclose(b["training"]["class_weight"], weight)

    # ------------------------------------------------------------ export

    def test_libsvm_export_agrees_with_svm_predict(self):
        if not shutil.which("svm-predict"):
            self.skipTest("libsvm-tools not installed")
        model, _ = self.train("-c", "svm")
        run("export", "--format", "libsvm", model, "-o", self.path("m.libsvm"), check=0)
        X, y = read_features(self.features)
        with open(self.path("data.libsvm"), "w") as f:
            for row, lab in zip(X, y):
                f.write(str(int(lab)) + "".join(f" {j + 1}:{float(v):.9g}" for j, v in enumerate(row)) + "\n")
        scaled = subprocess.run(["svm-scale", "-r", self.path("m.libsvm.scale"), self.path("data.libsvm")],
                                capture_output=True, text=True, check=True).stdout
        with open(self.path("scaled"), "w") as f:
            f.write(scaled)
        subprocess.run(["svm-predict", "-b", "1", self.path("scaled"), self.path("m.libsvm"), self.path("out")],
                       capture_output=True, check=True)
        lines = read_text(self.path("out")).split("\n")
        order = [int(v) for v in lines[0].split()[1:]]
        theirs = [[float(v) for v in l.split()] for l in lines[1:] if l]
        ours = self.predict_json(model, None, "--all-samples")["predictions"]
        self.assertEqual(len(theirs), len(ours))
        for t, o in zip(theirs, ours):
            p_stable = t[1 + order.index(1)]
            # svm-scale prints scaled values with %g (6 digits): agreement to 1e-3.
            self.assertAlmostEqual(p_stable, o["probability"], delta=1e-3)
            if abs(o["probability"] - 0.5) > 1e-3:
                self.assertEqual(int(t[0]), o["label"])

    def test_json_export_and_libsvm_refusals(self):
        model, _ = self.train("-c", "adaboost")
        j = json.loads(run("export", "--format", "json", model, check=0).stdout)
        self.assertEqual(j["classifier"]["type"], "adaboost")
        self.assertEqual(j["classifier"]["params"]["rounds"], 200)
        self.assertIn("values", j["classifier"]["state"]["threshold"])
        self.assertFails(["export", "--format", "libsvm", model, "-o", self.path("m.libsvm")], 2, r"needs an SVM")
        self.assertNoLeftovers("m.libsvm")

    # ------------------------------------------------------------ bad input

    def assertTrainFails(self, src, pattern, *args):
        self.assertFails(["train", src, *args, "-o", self.path("bad.gmb")], 1, pattern)
        self.assertNoLeftovers("bad.gmb")

    def test_one_class_only(self):
        X, y = read_features(self.features)
        src = self.path("one.h5")
        rewrite_features(self.features, src, rows=np.where(y == 1)[0])
        for c in CLASSIFIERS:
            self.assertTrainFails(src, r"one\.h5.*only one class present", "-c", c)

    def test_fewer_samples_than_k_or_components(self):
        X, y = read_features(self.features)
        src = self.path("tiny.h5")
        rewrite_features(self.features, src, rows=[0, 1, 4, 5])  # two sequences, one per class
        self.assertTrainFails(src, r"k = 7 needs at least 7 training samples", "-c", "knn", "--set", "knn.k=7")
        self.assertTrainFails(src, r"fewer than gmm\.components = 5", "-c", "gmm", "--set", "gmm.components=5")

    def test_nan_features(self):
        X, y = read_features(self.features)
        X = X.copy()
        X[7, 2] = np.nan
        src = self.path("nan.h5")
        rewrite_features(self.features, src, X=X)
        self.assertTrainFails(src, r"nan\.h5.*row 7 column 2.*(not finite|non-finite|NaN)", "-c", "svm")

    def test_empty_inputs(self):
        open(self.path("zero.h5"), "w").close()
        self.assertTrainFails(self.path("zero.h5"), r"zero\.h5", "-c", "svm")
        src = self.path("norows.h5")
        rewrite_features(self.features, src, rows=[])
        self.assertTrainFails(src, r"norows\.h5.*no samples", "-c", "svm")
        src = self.path("unlabelled.h5")
        _, y = read_features(self.features)
        rewrite_features(self.features, src, label=np.full(len(y), -1))
        self.assertTrainFails(src, r"no labelled samples", "-c", "svm")

    def test_grasps_input_needs_features(self):
        self.assertFails(["train", self.grasps, "-o", self.path("g.gmb")], 2, r"--features moments")
        run("train", self.grasps, "--features", "moments", "-c", "knn", "-o", self.path("g.gmb"), check=0)
        self.assertTrue(os.path.exists(self.path("g.gmb")))

    def test_truncated_unknown_version_and_foreign_bundles(self):
        model, _ = self.train("-c", "knn")
        text = read_text(model)
        self.write("trunc.gmb", text[: len(text) // 2])
        self.assertFails(["predict", "-m", self.path("trunc.gmb"), self.features], 1, r"trunc\.gmb.*truncated")
        self.write("v99.gmb", text.replace('"format_version": 1', '"format_version": 99', 1))
        self.assertFails(["predict", "-m", self.path("v99.gmb"), self.features], 1,
                         r"v99\.gmb.*unknown model bundle format_version 99.*newer")
        self.write("other.gmb", text.replace('"grasp-ml/model"', '"grasp-ml/objectmodel"', 1))
        self.assertFails(["predict", "-m", self.path("other.gmb"), self.features], 1, r"not a grasp-ml model bundle")
        self.write("empty.gmb", "")
        self.assertFails(["predict", "-m", self.path("empty.gmb"), self.features], 1, r"empty\.gmb.*empty file")
        self.assertFails(["export", "--format", "json", self.path("trunc.gmb"), "-o", self.path("x.json")], 1,
                         r"truncated")
        self.assertNoLeftovers("x.json")

    def test_model_refuses_other_hand_and_other_columns(self):
        model, _ = self.train("-c", "svm")
        other = hand_variant(name="other", joints=[{"name": "q0", "unit": "rad"}, {"name": "q1", "unit": "rad"}])
        og, _ = write_grasps(self, name="other.h5", hand=other, n=10)
        self.assertFails(["predict", "-m", model, og, "-o", self.path("p.csv")], 1,
                         r"other\.h5.*hand 'other'.*trained for hand 'cli2'")
        of = self.path("other_features.h5")
        run("extract", og, "--features", "moments", "-o", of, "-q", check=0)
        self.assertFails(["predict", "-m", model, of, "-o", self.path("p.csv")], 1, r"hand 'other'")
        hf = self.path("hist.h5")
        run("extract", self.grasps, "--features", "histogram", "-o", hf, "-q", check=0)
        self.assertFails(["predict", "-m", model, hf, "-o", self.path("p.csv")], 1,
                         r"feature columns differ.*first difference at column 0")
        self.assertNoLeftovers("p.csv")


if __name__ == "__main__":
    unittest.main()
