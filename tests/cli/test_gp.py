"""grasp-ml gp: fit / predict / eval / synth through the real binary, with
predictions checked against independent implementations: scikit-learn's
GaussianProcessRegressor (exact GP, SE-ARD kernel) and a numpy transcription
of the FITC predictive equations (Snelson & Ghahramani 2006) with the
neural-network covariance of thesis eq. 5.7."""
import csv
import json
import math
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402

QUICK = ["--restarts", "0", "--max-evaluations", "40"]


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def load_json(path):
    with open(path) as f:
        return json.load(f)


def features(model, poses):
    """The model's input map (docs/gp.md): x, z scaled to [-1, 1] over the
    training range; theta -> sin, cos."""
    r = model["inputs"]["ranges"]
    f = np.empty((len(poses), 4))
    for j in range(2):
        c, h = 0.5 * (r[j][0] + r[j][1]), 0.5 * (r[j][1] - r[j][0])
        f[:, j] = (poses[:, j] - c) / h
    t = poses[:, 2] * (math.pi / 180 if model["inputs"]["theta_unit"] == "deg" else 1.0)
    f[:, 2], f[:, 3] = np.sin(t), np.cos(t)
    return f


def nn_kernel(params, A, B):
    """GPML covNNone-style ARD NN covariance: sf2 asin(x~'Px~' / sqrt(...))."""
    ell, sf2 = np.exp(params[:-1]), np.exp(2 * params[-1])
    P = 1.0 / ell ** 2
    At = np.hstack([np.ones((len(A), 1)), A])
    Bt = np.hstack([np.ones((len(B), 1)), B])
    num = (At * P) @ Bt.T
    da = 1 + np.sum(At * At * P, 1)
    db = 1 + np.sum(Bt * Bt * P, 1)
    return sf2 * np.arcsin(num / np.sqrt(np.outer(da, db)))


class GpCliTest(CliTest):
    def grid(self, name="grid.csv", n="5", nt="9", extra=()):
        p = self.path(name)
        run("gp", "synth", "-o", p, "--nx", n, "--nz", n, "--ntheta", nt, *extra, check=0)
        return p

    def test_synth_fit_predict(self):
        g = self.grid()
        header, data = read_csv(g)
        self.assertEqual(header, ["x", "z", "theta", "joint0", "joint1", "joint2", "stability"])
        self.assertEqual(len(data), 225)
        m = self.path("object.gpm")
        run("gp", "fit", "--data", g, "--inputs", "x,z,theta", "--outputs", "joints,stability", "-o", m,
            "--inducing", "20", *QUICK, check=0)
        model = load_json(m)
        self.assertEqual(model["format"], "grasp-ml/object-model")
        self.assertEqual(model["version"], 1)
        self.assertEqual([o["name"] for o in model["outputs"]], ["joint0", "joint1", "joint2", "stability"])
        self.assertEqual(len(model["outputs"][0]["gp"]["support"]), 20)
        poses = self.write("poses.csv", "x,z,theta\n0,0,0\n0.01,-0.02,1.5\n0.01,-0.02,7.783185307179586\n")
        p = run("gp", "predict", m, poses, check=0)
        rows = list(csv.reader(p.stdout.splitlines()))
        self.assertEqual(rows[0][:5], ["x", "z", "theta", "joint0_mean", "joint0_var"])
        self.assertEqual(rows[0][-3:], ["stability_mean", "stability_var", "p_stable"])
        self.assertEqual(len(rows), 4)
        vals = np.array([[float(v) for v in r] for r in rows[1:]])
        self.assertTrue(np.all((vals[:, -1] >= 0) & (vals[:, -1] <= 1)))
        self.assertTrue(np.all(vals[:, 4] > 0))
        np.testing.assert_allclose(vals[1, 3:], vals[2, 3:], rtol=1e-9, atol=1e-12)  # theta + 2 pi

    def test_exact_gp_matches_scikit_learn(self):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
        g = self.grid(n="4", nt="7")
        m = self.path("exact.gpm")
        run("gp", "fit", "--data", g, "--outputs", "joint1", "--inference", "exact", "--covariance", "se_ard",
            "-o", m, *QUICK, check=0)
        model = load_json(m)
        out = model["outputs"][0]
        gp = out["gp"]
        p = np.array(gp["covariance"]["params"])
        kernel = ConstantKernel(math.exp(2 * p[-1]), "fixed") * RBF(np.exp(p[:-1]), "fixed") + \
            WhiteKernel(math.exp(2 * gp["log_sn"]), "fixed")
        _, data = read_csv(g)
        X = features(model, data[:, :3])
        ys = (data[:, 4] - out["target_mean"]) / out["target_sd"] - gp["mean"]
        sk = GaussianProcessRegressor(kernel, optimizer=None, normalize_y=False).fit(X, ys)
        rng = np.random.default_rng(5)
        q = np.column_stack([rng.uniform(-0.06, 0.06, 50), rng.uniform(-0.06, 0.06, 50), rng.uniform(-4, 4, 50)])
        qp = self.path("q.csv")
        np.savetxt(qp, q, delimiter=",", header="x,z,theta", comments="", fmt="%.17g")
        res = self.path("pred.csv")
        run("gp", "predict", m, qp, "-o", res, check=0)
        header, pred = read_csv(res)
        mu, sd = sk.predict(features(model, q), return_std=True)
        np.testing.assert_allclose(pred[:, 3], out["target_mean"] + out["target_sd"] * (mu + gp["mean"]), atol=1e-7)
        np.testing.assert_allclose(pred[:, 4], (out["target_sd"] * sd) ** 2, rtol=1e-6, atol=1e-10)

    def test_fitc_nn_matches_numpy_transcription(self):
        g = self.grid(n="5", nt="7")
        m = self.path("fitc.gpm")
        run("gp", "fit", "--data", g, "--outputs", "joint0", "--inducing", "15", "--inducing-method", "kmeans",
            "-o", m, *QUICK, check=0)
        model = load_json(m)
        out = model["outputs"][0]
        gp = out["gp"]
        p = np.array(gp["covariance"]["params"])
        _, data = read_csv(g)
        X = features(model, data[:, :3])
        y = (data[:, 3] - out["target_mean"]) / out["target_sd"] - gp["mean"]
        U = np.array(gp["support"])
        sn2 = math.exp(2 * gp["log_sn"])
        Kuu = nn_kernel(p, U, U)
        Kuu += gp["jitter"] * np.mean(np.diag(Kuu)) * np.eye(len(U))
        Kuf = nn_kernel(p, U, X)
        Qdiag = np.sum(Kuf * np.linalg.solve(Kuu, Kuf), 0)
        lam = np.diag(nn_kernel(p, X, X)) - Qdiag + sn2
        A = Kuu + (Kuf / lam) @ Kuf.T
        rng = np.random.default_rng(7)
        q = np.column_stack([rng.uniform(-0.05, 0.05, 40), rng.uniform(-0.05, 0.05, 40), rng.uniform(-3, 3, 40)])
        Ks = nn_kernel(p, features(model, q), U)
        mu = Ks @ np.linalg.solve(A, Kuf @ (y / lam))
        var = np.diag(nn_kernel(p, features(model, q), features(model, q))) - \
            np.sum(Ks * (np.linalg.solve(Kuu, Ks.T) - np.linalg.solve(A, Ks.T)).T, 1) + sn2
        qp = self.path("q.csv")
        np.savetxt(qp, q, delimiter=",", header="x,z,theta", comments="", fmt="%.17g")
        p2 = run("gp", "predict", m, qp, check=0)
        pred = np.array([[float(v) for v in r] for r in list(csv.reader(p2.stdout.splitlines()))[1:]])
        np.testing.assert_allclose(pred[:, 3], out["target_mean"] + out["target_sd"] * (mu + gp["mean"]), atol=1e-6)
        np.testing.assert_allclose(pred[:, 4], out["target_sd"] ** 2 * var, rtol=1e-5, atol=1e-9)

    def test_eval_writes_table_csv_and_png(self):
        g = self.grid(n="6", nt="9")
        d = self.path("ev")
        p = run("gp", "eval", "--data", g, "-o", d, *QUICK, check=0)
        self.assertRegex(p.stdout, r"exact\s+0\s+\d+\.\d+")
        self.assertRegex(p.stdout, r"fitc33\s+85\s")  # round(0.33 * 259)
        self.assertRegex(p.stdout, r"fitc5\s+13\s")
        with open(os.path.join(d, "gp_eval.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual({r["method"] for r in rows}, {"exact", "fitc33", "fitc5"})
        self.assertTrue(all(float(r["rmse"]) > 0 for r in rows))
        with open(os.path.join(d, "gp_eval_hist.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def test_fit_on_a_recorded_sim_grid_uses_its_grid_coordinates(self):
        # record --strategy grid over a full turn of theta: every pose distinct
        # (no -180 = 180 twice), and gp takes x, z, theta from the grid itself.
        g = self.path("grid.h5")
        run("record", "--hand", "sim:3f", "--object", "cylinder", "--strategy", "grid", "--grid", "2x2x3", "-q", "-o", g,
            check=0)
        m = self.path("m.gpm")
        run("gp", "fit", "--data", g, "--outputs", "joints", "-o", m, *QUICK, check=0)
        q = self.path("q.csv")
        with open(q, "w") as f:
            f.write("x,z,theta\n0,-0.05,0\n")
        p = run("gp", "predict", m, q, check=0)
        self.assertEqual(len(p.stdout.splitlines()), 2)

    def test_bad_input_is_reported_with_output_and_step(self):
        g = self.grid(n="4", nt="5")
        _, data = read_csv(g)
        lines = ["x,z,theta,joint0,flat"] + [f"{r[0]!r},{r[1]!r},{r[2]!r},{r[3]!r},0.5" for r in data]
        flat = self.write("flat.csv", "\n".join(lines) + "\n")
        m = self.path("m.gpm")
        self.assertFails(["gp", "fit", "--data", flat, "--outputs", "joint0,flat", "-o", m, *QUICK], 1,
                         r"output 'flat', input check: the output is constant")
        self.assertNoLeftovers("m.gpm")
        bad = self.write("nan.csv", "x,z,theta,joint0\n0,0,0,1\n0,1,0,2\n1,1,0,nan\n")
        self.assertFails(["gp", "fit", "--data", bad, "--outputs", "joint0", "-o", m], 1,
                         r"nan\.csv:4: column 'joint0': 'nan' is not a finite number")
        dup = self.write("dup.csv", "x,z,theta,joint0\n0,0,0,1\n0,1,0,2\n1,1,0,3\n0,1,0,2.5\n")
        self.assertFails(["gp", "fit", "--data", dup, "--outputs", "joint0", "-o", m], 1,
                         r"rows 1 and 3 have the same pose")
        self.assertFails(["gp", "fit", "--data", g, "--outputs", "joint0", "--inducing", "500", "-o", m], 1,
                         r"inducing-input selection: 500 inducing inputs requested but the data have only \d+ distinct")
        self.assertFails(["gp", "fit", "--data", g, "--outputs", "joint0", "--covariance", "matern", "-o", m], 2,
                         r"unknown covariance function 'matern'")
        self.assertFails(["gp", "fit", "--data", g, "--outputs", "elbow", "-o", m], 1, r"output 'elbow'")
        self.assertFails(["gp", "fit", "--data", g, "--outputs", "joint0", "--max-evaluations", "2",
                          "--restarts", "0", "--require-convergence", "-o", m], 1,
                         r"output 'joint0', hyperparameter optimisation: the optimiser did not converge")
        self.assertNoLeftovers("m.gpm")
        self.assertFails(["gp", "predict", self.path("missing.gpm"), g], 1, r"missing\.gpm")
        notmodel = self.write("x.gpm", '{"format": "grasp-ml/model", "version": 1}')
        self.assertFails(["gp", "predict", notmodel, g], 1, r"not a grasp-ml object model")


if __name__ == "__main__":
    unittest.main()
