#!/usr/bin/python3
"""Side-by-side benchmark: grasp-ml's classifiers (bench_learn) against
scikit-learn with the same data, the same ten folds and the same parameters
(thesis Table 4.2; configs/classifiers.json).

    /usr/bin/python3 scripts/bench/learn_vs_sklearn.py --bench build/bench/bench_learn [--threads 1]

Both sides run single-threaded by default (OMP/OpenBLAS pinned to one thread,
grasp-ml --threads 1). The scikit-learn side of a long run (6400 x 223 takes
tens of minutes) can be saved with --save-sklearn and reused with
--sklearn-results; every result records the load average (os.getloadavg) at
its start and end, so tables measured at different times say so.

Data: 6400 seeded synthetic samples of 25 dimensions (the size of moments +
joints) and 223 dimensions (raw taxels + joints), labels from a non-linear
function of a few latent factors with 8 % label noise. Prints a Markdown table
(docs/classifiers.md) and writes the raw numbers as JSON (--json)."""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402
from sklearn.ensemble import AdaBoostClassifier  # noqa: E402
from sklearn.mixture import GaussianMixture  # noqa: E402
from sklearn.neighbors import KNeighborsClassifier  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from sklearn.svm import SVC  # noqa: E402
from sklearn.tree import DecisionTreeClassifier  # noqa: E402


def make_data(n, d, latent, seed):
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, latent))
    A = rng.standard_normal((latent, d)) / np.sqrt(latent)
    X = z @ A + 0.3 * rng.standard_normal((n, d))
    score = z[:, 0] * z[:, 1] + 0.6 * z[:, 2] + 0.4 * np.sin(2 * z[:, 3])
    y = (score > 0).astype(np.int8)
    flip = rng.random(n) < 0.08
    y[flip] = 1 - y[flip]
    # Stratified ten folds: each class shuffled and dealt round robin.
    folds = np.zeros(n, dtype=np.int32)
    nxt = 0
    for c in (0, 1):
        idx = np.where(y == c)[0]
        rng.shuffle(idx)
        for i in idx:
            folds[i] = nxt
            nxt = (nxt + 1) % 10
    return X.astype(np.float32), y, folds


def write_bin(path, X, y, folds):
    with open(path, "wb") as f:
        f.write(np.array([X.shape[0], X.shape[1]], dtype=np.int64).tobytes())
        f.write(np.ascontiguousarray(X, dtype=np.float32).tobytes())
        f.write(y.astype(np.int8).tobytes())
        f.write(folds.astype(np.int32).tobytes())


class GmmBayes:
    """The same GMM Bayes classifier as grasp-ml's: per class a full-covariance
    mixture with K chosen by BIC over 1..19 (stop after 2 non-improving K),
    reg_covar 1e-6, tol 1e-3, k-means init, empirical priors."""

    def __init__(self, max_components=19, patience=2):
        self.max_components, self.patience = max_components, patience

    def fit(self, X, y):
        self.models, self.log_prior = [], []
        for c in (0, 1):
            Xc = X[y == c]
            best, since = None, 0
            for k in range(1, min(self.max_components, len(Xc)) + 1):
                g = GaussianMixture(k, covariance_type="full", reg_covar=1e-6, tol=1e-3, max_iter=100,
                                    random_state=1).fit(Xc)
                b = g.bic(Xc)
                if best is None or b < best[0]:
                    best, since = (b, g), 0
                else:
                    since += 1
                    if since >= self.patience:
                        break
            self.models.append(best[1])
            self.log_prior.append(np.log(len(Xc) / len(X)))
        return self

    def predict_proba(self, X):
        l = np.stack([m.score_samples(X) + lp for m, lp in zip(self.models, self.log_prior)], axis=1)
        l -= l.max(axis=1, keepdims=True)
        p = np.exp(l)
        return p / p.sum(axis=1, keepdims=True)

    def predict(self, X):
        return (self.predict_proba(X)[:, 1] > 0.5).astype(int)


def sklearn_models():
    return {
        "svm": lambda: make_pipeline(StandardScaler(), SVC(C=0.4, gamma=0.03, kernel="rbf", probability=True,
                                                           random_state=1)),
        "adaboost": lambda: make_pipeline(StandardScaler(), AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=1), n_estimators=200, algorithm="SAMME.R")),
        "knn": lambda: make_pipeline(StandardScaler(), KNeighborsClassifier(n_neighbors=3)),
        "gmm": lambda: make_pipeline(StandardScaler(), GmmBayes()),
    }


def run_sklearn(X, y, folds, types):
    out = []
    for name in types:
        make = sklearn_models()[name]
        load0 = os.getloadavg()[0]
        t0, p0 = time.perf_counter(), time.process_time()
        correct = correct_sign = 0
        for k in range(10):
            tr, te = folds != k, folds == k
            m = make().fit(X[tr], y[tr])
            pred = m.predict(X[te])
            if name == "svm":
                # The label of svm-predict -b 1 and of grasp-ml: the class of
                # larger Platt probability (SVC.predict takes the sign of the
                # decision value instead, kept as accuracy_sign_rule).
                correct_sign += int((pred == y[te]).sum())
                pred = m.predict_proba(X[te]).argmax(axis=1)
            correct += int((pred == y[te]).sum())
        cv = time.perf_counter() - t0
        cv_cpu = time.process_time() - p0
        m = make().fit(X, y)
        reps = 200
        t1, c1 = time.perf_counter(), time.thread_time()
        for r in range(reps):
            m.predict_proba(X[r:r + 1])
        lat = (time.perf_counter() - t1) / reps * 1e6
        lat_cpu = (time.thread_time() - c1) / reps * 1e6
        out.append({"classifier": name, "cv_seconds": cv, "cv_cpu_seconds": cv_cpu, "accuracy": 100.0 * correct / len(y),
                    **({"accuracy_sign_rule": 100.0 * correct_sign / len(y)} if name == "svm" else {}), "latency_us": lat,
                    "latency_cpu_us": lat_cpu, "load": [load0, os.getloadavg()[0]], "when": time.strftime("%Y-%m-%d %H:%M", time.gmtime())})
        print(f"sklearn {name}: cv {cv:.2f} s ({cv_cpu:.2f} s CPU), accuracy {out[-1]['accuracy']:.2f} %, latency {lat:.1f} us",
              file=sys.stderr)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", required=True, help="path of the bench_learn executable")
    ap.add_argument("--threads", type=int, default=1, help="grasp-ml threads (scikit-learn runs single-threaded)")
    ap.add_argument("--classifiers", default="svm,adaboost,knn,gmm")
    ap.add_argument("--samples", type=int, default=6400)
    ap.add_argument("--dims", default="25,223", help="which data sets: 25 (moments+joints), 223 (raw+joints)")
    ap.add_argument("--json", help="write all numbers here")
    ap.add_argument("--only-sklearn", action="store_true", help="run the scikit-learn side only (with --save-sklearn)")
    ap.add_argument("--save-sklearn", help="write the scikit-learn results here")
    ap.add_argument("--sklearn-results", help="reuse scikit-learn results saved by --save-sklearn")
    a = ap.parse_args()
    types = a.classifiers.split(",")
    results = []
    saved = {}
    if a.sklearn_results:
        with open(a.sklearn_results) as f:
            for r in json.load(f):
                saved[(r["samples"], r["dims"], r["classifier"])] = r
    sk_out = []
    with tempfile.TemporaryDirectory() as tmp:
        for d, latent in ((25, 6), (223, 10)):
            if str(d) not in a.dims.split(","):
                continue
            X, y, folds = make_data(a.samples, d, latent, seed=d)
            path = os.path.join(tmp, f"data{d}.bin")
            write_bin(path, X, y, folds)
            if a.sklearn_results:
                theirs = [saved[(a.samples, d, t)] for t in types]
            else:
                theirs = run_sklearn(X, y, folds, types)
                sk_out += [dict(t, samples=a.samples, dims=d) for t in theirs]
                if a.save_sklearn:
                    with open(a.save_sklearn, "w") as f:
                        json.dump(sk_out, f, indent=2)
            if a.only_sklearn:
                continue
            ours = []
            for t in types:
                load0 = os.getloadavg()[0]
                o = json.loads(subprocess.run([a.bench, path, "--threads", str(a.threads), "--classifiers", t],
                                              check=True, capture_output=True, text=True).stdout)["results"][0]
                o["load"] = [load0, os.getloadavg()[0]]
                o["when"] = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
                print(f"grasp-ml {t}: cv {o['cv_seconds']:.2f} s, accuracy {o['accuracy']:.2f} %, "
                      f"latency {o['latency_us']:.1f} us", file=sys.stderr)
                ours.append(o)
            for o, t in zip(ours, theirs):
                results.append({"dims": d, "classifier": o["classifier"], "graspml": o, "sklearn": t})
    if a.only_sklearn:
        return
    # Ratios of CPU time: on a shared machine wall times depend on the load.
    print(f"| data | classifier | grasp-ml 10-fold CV: CPU (wall) | scikit-learn 10-fold CV: CPU (wall) | CPU time ratio | "
          f"grasp-ml acc. | sklearn acc. | grasp-ml latency: wall (CPU) | sklearn latency: wall (CPU) | "
          f"load (grasp-ml / sklearn) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        g, s = r["graspml"], r["sklearn"]
        gc, sc = g.get("cv_cpu_seconds", float("nan")), s.get("cv_cpu_seconds", float("nan"))
        print(f"| {a.samples}x{r['dims']} | {r['classifier']} | {gc:.2f} s ({g['cv_seconds']:.2f} s) | "
              f"{sc:.2f} s ({s['cv_seconds']:.2f} s) | "
              f"{gc / sc:.2f} | {g['accuracy']:.2f} % | {s['accuracy']:.2f} % | "
              f"{g['latency_us']:.1f} µs ({g.get('latency_cpu_us', float('nan')):.1f}) | "
              f"{s['latency_us']:.0f} µs ({s.get('latency_cpu_us', float('nan')):.0f}) | "
              f"{g['load'][0]:.1f}–{g['load'][1]:.1f} / {s['load'][0]:.1f}–{s['load'][1]:.1f} |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
