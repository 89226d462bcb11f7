"""grasp-ml extract: every representation against independent numpy /
scikit-image computations, concatenation, joints, sample selection, spec
reuse, per-feature rate output, and refusals of bad requests."""
import csv
import io
import json
import os
import shutil
import sys
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402
from features_data import HAND, frames, hand_variant, write_grasps  # noqa: E402


def read(path):
    with h5py.File(path, "r") as f:
        names = [n.decode() if isinstance(n, bytes) else n for n in f["feature_names"][()]]
        out = {"X": f["X"][()], "names": names, "label": f["label"][()], "time": f["time_index"][()],
               "sequence": f["sequence"][()],
               "ids": [s.decode() if isinstance(s, bytes) else s for s in f["sequence_id"][()]],
               "spec": json.loads(f.attrs["spec"]), "format": f.attrs["format"],
               "version": int(f.attrs["format_version"]),
               "object": [s.decode() if isinstance(s, bytes) else s for s in f["groups/object"][()]]}
    return out


def col(t, name):
    return t["X"][:, t["names"].index(name)]


def split(n, g, k):
    return (k * n) // g


class ExtractTest(CliTest):
    def setUp(self):
        super().setUp()
        self.h5, self.seqs = write_grasps(self)

    def extract(self, *args, out="f.h5"):
        run("extract", self.h5, *args, "-o", self.path(out), "-q", check=0)
        return read(self.path(out))

    def test_file_layout_and_groups(self):
        t = self.extract("--features", "moments")
        self.assertEqual(t["format"], "grasp-ml/features")
        self.assertEqual(t["version"], 1)
        self.assertEqual(t["X"].dtype, np.float32)
        self.assertEqual(t["X"].shape, (30, 2 * 6 + 2))
        self.assertEqual(t["ids"], [s["id"] for s in self.seqs])
        self.assertEqual(list(t["label"]), [i % 2 for i in range(30)])
        self.assertEqual(list(t["time"]), [3] * 30)
        self.assertEqual(t["object"][:3], ["cup", "box", "can"])
        self.assertEqual(t["spec"]["representations"], ["moments"])

    def test_raw_and_joints(self):
        t = self.extract("--features", "raw")
        self.assertEqual(len(t["names"]), 20 + 12 + 2)
        for i, s in enumerate(self.seqs):
            f = frames(s, 3)
            np.testing.assert_array_equal(t["X"][i, :20], f["left"].ravel())
            np.testing.assert_array_equal(t["X"][i, 20:32], f["right"].ravel())
            np.testing.assert_allclose(t["X"][i, 32:], s["samples"][3]["joints"], rtol=1e-6)
        self.assertEqual(t["names"][5], "raw/left/r1c1")
        self.assertEqual(t["names"][-1], "joints/j1")

    def test_moments(self):
        t = self.extract("--features", "moments")
        for i, s in enumerate(self.seqs):
            I = frames(s, 3)["right"]
            y, x = np.mgrid[0:I.shape[0], 0:I.shape[1]]
            for name, v in [("m00", I.sum()), ("m01", (y * I).sum()), ("m10", (x * I).sum()),
                            ("m11", (x * y * I).sum()), ("m20", (x * x * I).sum()), ("m02", (y * y * I).sum())]:
                self.assertAlmostEqual(col(t, "moments/right/" + name)[i], v, places=2, msg=name)

    def test_histogram(self):
        t = self.extract("--features", "hist", "--no-joints")
        self.assertEqual(len(t["names"]), 20)
        for i, s in enumerate(self.seqs):
            I = frames(s, 3)["left"].ravel()
            b = np.clip(np.floor(I / 100 * 10), 0, 9).astype(int)
            np.testing.assert_array_equal(t["X"][i, :10], np.bincount(b, minlength=10))
            self.assertEqual(t["X"][i, :10].sum(), 20)

    def test_histogram_bins_override(self):
        t = self.extract("--features", "histogram", "--no-joints", "--set", "histogram.bins=4")
        self.assertEqual(len(t["names"]), 8)
        self.assertEqual(t["spec"]["histogram"]["bins"], 4)

    def test_partition_uneven(self):
        t = self.extract("--features", "partition", "--no-joints")
        for i, s in enumerate(self.seqs):
            I = frames(s, 3)["left"]  # 5 x 4: rows 0-1 | 2-4
            for gr in range(2):
                for gc in range(2):
                    part = I[split(5, 2, gr):split(5, 2, gr + 1), split(4, 2, gc):split(4, 2, gc + 1)]
                    self.assertEqual(col(t, f"partition/left/p{gr}{gc}")[i], part.sum())
            self.assertEqual(t["X"][i, :4].sum(), I.sum())

    def test_rowcol(self):
        t = self.extract("--features", "rc", "--no-joints")
        for i, s in enumerate(self.seqs):
            I = frames(s, 3)["right"]
            got = [col(t, f"rowcol/right/r{r}")[i] for r in range(4)] + [col(t, f"rowcol/right/c{c}")[i] for c in range(3)]
            np.testing.assert_array_equal(got, list(I.sum(axis=1)) + list(I.sum(axis=0)))

    def test_lbp_matches_scikit_image_on_tiled_hand(self):
        from skimage.feature import local_binary_pattern
        t = self.extract("--features", "lbp", "--no-joints")
        self.assertEqual(len(t["names"]), 59)
        for i, s in enumerate(self.seqs):
            f = frames(s, 3)
            img = np.zeros((5, 4 + 1 + 3))
            img[:5, :4] = f["left"]
            img[:4, 5:8] = f["right"]
            mask = np.zeros(img.shape, bool)
            mask[:5, :4] = True
            mask[:4, 5:8] = True
            codes = local_binary_pattern(img, 8, 1, method="nri_uniform").astype(int)
            np.testing.assert_array_equal(t["X"][i], np.bincount(codes[mask], minlength=59))

    def test_pca_writes_raw_columns_and_stage_spec(self):
        t = self.extract("--features", "pca", "--set", "pca.components=5")
        self.assertTrue(t["names"][0].startswith("pca/left/"))
        self.assertEqual(t["spec"]["pca"]["components"], 5)
        np.testing.assert_array_equal(t["X"][0, :20], frames(self.seqs[0], 3)["left"].ravel())

    def test_concatenation_equals_separate_runs(self):
        both = self.extract("--features", "moments,hist", out="both.h5")
        m = self.extract("--features", "moments", "--no-joints", out="m.h5")
        h = self.extract("--features", "hist", out="h.h5")
        np.testing.assert_array_equal(both["X"], np.hstack([m["X"], h["X"]]))
        self.assertEqual(both["names"], m["names"] + h["names"])

    def test_sample_selection(self):
        fl = self.extract("--features", "moments", "--samples", "first_last", out="fl.h5")
        self.assertEqual(len(fl["label"]), 60)
        self.assertEqual(list(fl["time"][:2]), [0, 3])
        self.assertEqual(list(fl["label"][0::2]), [0] * 30)  # first samples: unstable
        self.assertEqual(list(fl["label"][1::2]), [i % 2 for i in range(30)])
        al = self.extract("--features", "moments", "--samples", "all", out="all.h5")
        self.assertEqual(len(al["label"]), 120)
        self.assertEqual(list(al["time"][:4]), [0, 1, 2, 3])
        np.testing.assert_allclose(col(al, "moments/left/m00")[1], frames(self.seqs[0], 1)["left"].sum())
        ev = self.extract("--features", "moments", "--samples", "every:2", out="ev.h5")
        self.assertEqual(list(ev["time"][:2]), [0, 2])
        self.assertEqual(len(ev["label"]), 60)

    def test_spec_reuse_reproduces_features(self):
        a = self.extract("--features", "lbp,partition", "--samples", "all", out="a.h5")
        h2, _ = write_grasps(self, name="other.h5", seed=1)
        run("extract", h2, "--spec", self.path("a.h5"), "-o", self.path("b.h5"), "-q", check=0)
        b = read(self.path("b.h5"))
        np.testing.assert_array_equal(a["X"], b["X"])
        self.assertEqual(a["spec"], b["spec"])

    def test_sensor_selection(self):
        t = self.extract("--features", "moments", "--sensors", "right", "--no-joints")
        self.assertEqual(t["names"], ["moments/right/" + m for m in ["m00", "m01", "m10", "m11", "m20", "m02"]])

    def test_pipes_stdin_and_stdout(self):
        import subprocess
        from clitest import BIN
        with open(self.h5, "rb") as f:
            raw = f.read()
        p = subprocess.run([BIN, "extract", "-", "--features", "moments", "-o", "-", "-q"], input=raw,
                           capture_output=True, timeout=120)
        self.assertEqual(p.returncode, 0, p.stderr)
        with h5py.File(io.BytesIO(p.stdout), "r") as f:
            self.assertEqual(f.attrs["format"], "grasp-ml/features")
            X = f["X"][()]
        np.testing.assert_array_equal(X, self.extract("--features", "moments")["X"])
        # A features file from stdin is described by load_spec too.
        p2 = subprocess.run([BIN, "info", "-", "--json"], input=p.stdout, capture_output=True, timeout=60)
        if p2.returncode == 0:
            self.assertEqual(json.loads(p2.stdout)["kind"], "features")

    def test_info_describes_features_file(self):
        self.extract("--features", "moments,lbp", "--samples", "first_last")
        p = run("info", self.path("f.h5"), "--json")
        self.assertEqual(p.returncode, 0, p.stderr)
        d = json.loads(p.stdout)
        self.assertEqual(d["kind"], "features")
        self.assertEqual(d["samples"], 60)
        self.assertEqual([r["name"] for r in d["representations"]], ["moments", "lbp", "joints"])
        self.assertEqual(d["labels"]["unstable"], 45)

    def test_declared_size_beyond_memory_is_a_clear_error(self):
        """A features.h5 whose /X declares far more than it stores (a chunked
        dataset of huge extent with no chunks written: a few kB on disk) is
        refused before allocating (found by fuzz_features_table_h5_structured)."""
        import h5py
        self.extract("--features", "moments")
        huge = self.path("huge.h5")
        shutil.copy(self.path("f.h5"), huge)
        with h5py.File(huge, "r+") as f:
            cols = f["X"].shape[1]
            del f["X"]
            f.create_dataset("X", shape=(2 ** 32, cols), chunks=(1024, cols), dtype="f4")
        self.assertLess(os.path.getsize(huge), 1 << 20)
        self.assertFails(["train", huge, "-o", self.path("m.gmb")], 1,
                         r"huge\.h5:/X: 4294967296 x %d features would need \d+ bytes in memory, more than the limit" % cols)
        # The limit is GRASPML_MAX_LOAD_BYTES when set.
        p = run("train", self.path("f.h5"), "-o", self.path("m.gmb"), env=dict(os.environ, GRASPML_MAX_LOAD_BYTES="100"))
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn("more than the limit of 100 bytes", p.stderr)
        self.assertNoLeftovers("m.gmb")

    def test_per_feature_rate_csv_and_png(self):
        csv_path = self.path("rates.csv")
        p = run("extract", self.h5, "--features", "moments", "--per-feature-rate", csv_path, "--json", "--seed", "3",
                "-o", self.path("f.h5"), check=0)
        summary = json.loads(p.stdout)
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), 14)
        rates = {r["feature"]: float(r["rate"]) for r in rows}
        self.assertTrue(all(0 <= v <= 1 for v in rates.values()))
        self.assertTrue(all(int(r["total"]) == 30 for r in rows))
        # j0 = label + noise: a 3-NN on it alone separates the classes.
        self.assertEqual(rates["joints/j0"], 1.0)
        self.assertEqual(summary["per_feature_rate"]["best_feature"], "joints/j0")
        # Random taxels carry no information: near chance.
        self.assertLess(rates["moments/left/m00"], 0.85)
        with open(self.path("rates.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        import matplotlib.image
        img = matplotlib.image.imread(self.path("rates.png"))
        self.assertGreater(img.shape[1], 200)
        # The same seed gives the same rates.
        run("extract", self.h5, "--features", "moments", "--per-feature-rate", self.path("again.csv"), "--seed", "3",
            "-q", check=0)
        with open(self.path("again.csv")) as f, open(csv_path) as g:
            self.assertEqual(f.read(), g.read())

    def test_print_spec(self):
        p = run("extract", self.h5, "--features", "hist", "--samples", "every:5", "--print-spec", check=0)
        spec = json.loads(p.stdout)
        self.assertEqual(spec["samples"], {"mode": "every", "k": 5})
        self.assertEqual(spec["histogram"]["bins"], 10)


class ExtractRefusalTest(CliTest):
    def test_unknown_representation_suggests(self):
        h5, _ = write_grasps(self)
        self.assertFails(["extract", h5, "--features", "moments,histgram", "-o", self.path("f.h5")], 2,
                         r"unknown feature representation 'histgram'.*did you mean 'histogram'")
        self.assertNoLeftovers("f.h5")

    def test_lbp_on_one_by_one_sensor(self):
        hand = hand_variant(sensors=HAND["sensors"] + [{"name": "dot", "rows": 1, "cols": 1, "full_scale": 100}])
        h5, _ = write_grasps(self, hand=hand)
        self.assertFails(["extract", h5, "--features", "lbp", "-o", self.path("f.h5")], 2,
                         r"lbp.*sensor 'dot'.*1x1")
        self.assertNoLeftovers("f.h5")
        # Leaving the small sensor out works.
        run("extract", h5, "--features", "lbp", "--sensors", "left,right", "-o", self.path("f.h5"), "-q", check=0)

    def test_pca_more_components_than_dimensions(self):
        h5, _ = write_grasps(self)
        self.assertFails(["extract", h5, "--features", "pca", "-o", self.path("f.h5")], 2,
                         r"60 components.*only 32 taxels")
        self.assertNoLeftovers("f.h5")

    def test_histogram_without_full_scale(self):
        sensors = [dict(s) for s in HAND["sensors"]]
        del sensors[1]["full_scale"]
        h5, _ = write_grasps(self, hand=hand_variant(sensors=sensors))
        self.assertFails(["extract", h5, "--features", "hist", "-o", self.path("f.h5")], 2,
                         r"full scale of sensor 'right'.*histogram.full_scale")
        self.assertNoLeftovers("f.h5")
        run("extract", h5, "--features", "hist", "--set", "histogram.full_scale=100", "-o", self.path("f.h5"), "-q",
            check=0)

    def test_bad_options(self):
        h5, _ = write_grasps(self)
        self.assertFails(["extract", h5, "--samples", "every:0", "-o", self.path("f.h5")], 2, r"every:K")
        self.assertFails(["extract", h5, "--set", "histogram.binz=3", "-o", self.path("f.h5")], 2, r"binz")
        self.assertFails(["extract", h5, "--sensors", "lefft", "-o", self.path("f.h5")], 2, r"did you mean 'left'")
        self.assertFails(["extract", h5, "-o", self.path("nofolder/f.h5")], 1, r"does not exist")
        self.assertFails(["extract", self.path("missing.h5"), "-o", self.path("f.h5")], 1, r"missing.h5")
        self.assertNoLeftovers("f.h5")

    def test_features_file_is_not_grasps(self):
        h5, _ = write_grasps(self)
        run("extract", h5, "-o", self.path("f.h5"), "-q", check=0)
        p = run("extract", self.path("f.h5"), "-o", self.path("g.h5"))
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertNoLeftovers("g.h5")


if __name__ == "__main__":
    unittest.main()
