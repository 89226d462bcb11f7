#!/usr/bin/python3
"""GP object-model benchmark, grasp-ml beside scikit-learn, in one run on the
same grid (thesis 5.3.2): fit on the 3,025-point grid, then the evaluations of
one four-grasp planning experiment (mean + variance at 0.5 M poses for each
measurement GP, mean at 3 M poses for the stability GP).

scikit-learn has neither the neural-network (arcsine) covariance nor FITC, so
its side is GaussianProcessRegressor, exact, with an ARD squared-exponential
kernel (ConstantKernel * RBF + WhiteKernel), n_restarts_optimizer=0, the same
standardised features. Its exact prediction at 0.5 M / 3 M poses is timed on
--sk-poses poses (default 50,000) and scaled linearly (marked "extrapolated").

usage: /usr/bin/python3 scripts/bench/gp_vs_sklearn.py BUILD_DIR [--threads 2] [--sk-poses N]
"""
import argparse
import json
import math
import os
import subprocess
import tempfile
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sk-poses", type=int, default=50000)
    a = ap.parse_args()
    env = dict(os.environ, OMP_NUM_THREADS=str(a.threads), OPENBLAS_NUM_THREADS=str(a.threads),
               MKL_NUM_THREADS=str(a.threads))
    gm = os.path.join(a.build, "apps", "grasp-ml", "grasp-ml")
    bench = os.path.join(a.build, "bench", "bench_gp")
    tmp = tempfile.mkdtemp(prefix="gpbench-")
    grid = os.path.join(tmp, "grid.csv")
    subprocess.run([gm, "gp", "synth", "-o", grid], check=True, env=env)
    ours = json.loads(subprocess.run([bench, grid, "--threads", str(a.threads)], check=True, env=env,
                                     capture_output=True, text=True).stdout)

    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    data = np.loadtxt(grid, delimiter=",", skiprows=1)
    X = np.column_stack([data[:, 0] / 0.05, data[:, 1] / 0.05, np.sin(data[:, 2]), np.cos(data[:, 2])])
    outputs = data[:, 3:]
    rng = np.random.default_rng(1)
    q = np.column_stack([rng.uniform(-1, 1, a.sk_poses), rng.uniform(-1, 1, a.sk_poses)])
    th = rng.uniform(-math.pi, math.pi, a.sk_poses)
    Q = np.column_stack([q, np.sin(th), np.cos(th)])
    sk_fit, sk_pred_mv, sk_pred_m = 0.0, 0.0, 0.0
    for c in range(outputs.shape[1]):
        y = (outputs[:, c] - outputs[:, c].mean()) / outputs[:, c].std()
        k = ConstantKernel(1.0, (1e-2, 1e2)) * RBF(np.ones(4), (1e-2, 1e2)) + WhiteKernel(0.01, (1e-8, 1.0))
        t0 = time.perf_counter()
        g = GaussianProcessRegressor(k, n_restarts_optimizer=0, random_state=0).fit(X, y)
        sk_fit += time.perf_counter() - t0
        t0 = time.perf_counter()
        if c < outputs.shape[1] - 1:
            g.predict(Q, return_std=True)
            sk_pred_mv += (time.perf_counter() - t0) * 500000 / a.sk_poses
        else:
            g.predict(Q)
            sk_pred_m += (time.perf_counter() - t0) * 3000000 / a.sk_poses
    p = ours["predict_fitc151"]
    rows = [
        ("fit, exact, all outputs (s)", ours["fit_exact"]["wall_s"], sk_fit),
        ("fit, FITC m=151, all outputs (s)", ours["fit_fitc"]["wall_s"], None),
        (f"mean+var, {p['measurement_gps']} GPs x 0.5 M poses (s)", p["measurement_mean_var_wall_s"], sk_pred_mv),
        ("mean, stability GP x 3 M poses (s)", p["stability_mean_wall_s"], sk_pred_m),
        ("planning evaluations total (s)", p["total_wall_s"], sk_pred_mv + sk_pred_m),
    ]
    print(f"grid {ours['grid_points']} points, {a.threads} threads; grasp-ml: NN-ARD covariance "
          f"(exact: hyperparameters on a 1,000-point subset, see docs/gp.md; planning with FITC m=151); "
          f"scikit-learn {__import__('sklearn').__version__}: exact GPR, RBF-ARD, predictions extrapolated "
          f"from {a.sk_poses} poses")
    print(f"{'':52s} {'grasp-ml':>10s} {'scikit-learn':>13s}")
    for name, o, s in rows:
        print(f"{name:52s} {o:10.2f} {('%13.2f' % s) if s is not None else '%13s' % 'n/a (no FITC)'}")
    print(f"grasp-ml CPU seconds for the planning evaluations: {p['total_cpu_s']:.2f}")


if __name__ == "__main__":
    main()
