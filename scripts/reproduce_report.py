#!/usr/bin/python3
"""Write the thesis-reproduction report (issue 12) from the outputs of
scripts/reproduce-thesis.sh: for each table of the thesis, grasp-ml's table
beside the thesis's published numbers (scripts/thesis_reference.json, read
from the thesis text), a generated sentence on what agrees and what does not,
and the plots. Every number in the report comes from the run's output files;
the only fixed text is the description of the setup and of the reasons a
simulated reproduction can differ.

    reproduce_report.py OUT --mode quick|full --seed N --reference REF [--publish DIR]

Exits 1 if an expected output is missing (the CI check that every table and
plot is present)."""
import argparse
import csv
import datetime
import json
import os
import re
import platform
import shutil
import subprocess
import sys

CLASSIFIERS = {"svm": "SVM", "gmm": "GMM", "knn": "KNN", "adaboost": "AdaBoost"}
missing = []


def need(path):
    if not os.path.exists(path):
        missing.append(path)
        return False
    return True


def read(path):
    return open(path).read() if need(path) else ""


def load(path):
    return json.load(open(path)) if need(path) else None


def fmt(v, pct=False):
    if v is None:
        return "-"
    if isinstance(v, list):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.1f}" if pct else f"{v:.2f}"
    return str(v)


def thesis_table(ref, key, pct=None):
    """The thesis's table `key` as Markdown, with its caption and source line."""
    t = ref["tables"].get(key)
    if t is None:
        return f"*(Table {key} is not in the reference file.)*\n"
    pct = pct if pct is not None else any(isinstance(v, float) and v > 1.5 for r in t["rows"] for v in r.get("values") or [])
    lines = [f"Thesis Table {key} — {t['title']} (section {t['section']}, thesis text line {t['source_line']}):", "",
             "| | " + " | ".join(str(c) for c in t["columns"]) + " |", "|---" * (len(t["columns"]) + 1) + "|"]
    for r in t["rows"]:
        vals = r.get("values") or []
        lines.append(f"| {r['name']} | " + " | ".join(fmt(v, pct) for v in vals) + " |")
    return "\n".join(lines) + "\n"


_findings_shown = set()


def thesis_findings(ref, key):
    """The thesis's findings about table `key`, each only once in the report."""
    t = ref["tables"].get(key, {})
    out = ""
    for f in t.get("findings", []):
        if f["finding"] in _findings_shown:
            continue
        _findings_shown.add(f["finding"])
        out += f"- Thesis (line {f.get('source_line', '?')}): {f['finding']}\n"
    return out


def cell_rates(results):
    """{(unit, feature, classifier): rate} of the ok cells of an eval results.json."""
    out = {}
    for c in results["cells"]:
        if c.get("status") == "ok" and c.get("n"):
            out[(c["unit"], c["feature"], c["classifier"])] = c["correct"] / c["n"]
    return out


def best_by(rates, key_index):
    """Count how often each classifier (key_index 2) or feature (1) is best in a unit."""
    units = sorted({k[0] for k in rates})
    wins = {}
    for u in units:
        cells = {k: v for k, v in rates.items() if k[0] == u}
        top = max(cells.values())
        for k, v in cells.items():
            if v == top:
                wins[k[key_index]] = wins.get(k[key_index], 0) + 1
    return wins, len(units)


def thesis_wins(ref):
    """Best classifier per (feature, data set) row of Tables 4.4-4.5 by the printed rates."""
    wins, rows = {}, 0
    feat_best = {}
    for key in ("4.4", "4.5"):
        t = ref["tables"][key]
        for r in t["rows"]:
            if r.get("dataset", "").lower().startswith("mean") or "mean" in r["name"].lower():
                continue
            vals = r.get("values") or []
            pairs = [(v, c) for v, c in zip(vals, t["columns"]) if v is not None]
            if not pairs:
                continue
            rows += 1
            top = max(v for v, _ in pairs)
            for v, c in pairs:
                if v == top:
                    wins[c] = wins.get(c, 0) + 1
            ds = r.get("dataset")
            if ds and (ds not in feat_best or top > feat_best[ds][0]):
                feat_best[ds] = (top, r.get("feature"))
    fwins = {}
    for _, (_, f) in feat_best.items():
        fwins[f] = fwins.get(f, 0) + 1
    return wins, rows, fwins, len(feat_best)


def top_of(counts):
    if not counts:
        return "none"
    m = max(counts.values())
    return ", ".join(sorted(k for k, v in counts.items() if v == m))


def pooled_counts(cells, key):
    """{key(cell): [correct, tested]} over the computed cells; key returning
    None leaves a cell out."""
    pooled = {}
    for c in cells:
        k = key(c) if c.get("status") == "ok" and c.get("n") else None
        if k is not None:
            pc = pooled.setdefault(k, [0, 0])
            pc[0] += c["correct"]
            pc[1] += c["n"]
    return pooled


def not_computed(res, ref, md):
    """Say which cells are "-" and why, grouped by reason, and how the data
    set sizes compare with the thesis's Table 4.3 (its GMM rule is a sample
    size rule, so smaller sets lose whole GMM columns)."""
    cells = res.get("cells", [])
    skipped = [c for c in cells if c.get("status") == "skipped"]
    if not skipped:
        return
    groups = {}
    for c in skipped:
        reason = c.get("reason", "not computed")
        rule = re.search(r"\((skip\.[a-z_.]+ = [^,)]+)", reason)
        why = rule.group(1) if rule else re.sub(r"^\S+\.h5: ", "", reason)
        g = groups.setdefault(why, {"classifiers": set(), "units": set(), "n": 0})
        g["classifiers"].add(CLASSIFIERS.get(c.get("classifier", "?"), c.get("classifier", "?")))
        g["units"].add(c.get("unit", "?"))
        g["n"] += 1
    md.append(f"**Cells not computed** ({len(skipped)} of {len(cells)}, shown as \"-\"):\n")
    for why, g in sorted(groups.items()):
        md.append(f"- {g['n']} cells ({', '.join(sorted(g['classifiers']))} on "
                  f"{', '.join(sorted(g['units'], key=lambda u: (len(u), u)))}): {why}")
    gmm = [c for c in cells if c.get("classifier") == "gmm"]
    if gmm and all(c.get("status") == "skipped" for c in gmm):
        md.append("\nNo GMM cell was computed: the thesis's rule for omitting GMM (too few training samples for "
                  "D6–D11, too many dimensions for raw data, line 829) is applied as `configs/eval.json` `skip.gmm`, "
                  "and every data set of this run is below its sample minimum.")
    n_ours = {}
    for c in cells:
        if c.get("status") == "ok":
            n_ours[c["unit"]] = max(n_ours.get(c["unit"], 0), int(c.get("n", 0)))
    rows = ref.get("tables", {}).get("4.3", {}).get("rows", [])
    n_th = {r["name"].replace("_", "").replace("{", "").replace("}", ""): r["values"][0] for r in rows
            if r.get("values")}
    both = [u for u in sorted(n_ours, key=lambda u: (len(u), u)) if u in n_th]
    if both:
        ratio = [n_ours[u] / float(n_th[u]) for u in both if float(n_th[u]) > 0]
        md.append("\nBalanced sample sizes, grasp-ml / thesis (Table 4.3): " +
                  ", ".join(f"{u} {n_ours[u]} / {n_th[u]}" for u in both) +
                  (f" (grasp-ml has {min(ratio):.2f}–{max(ratio):.2f}× the thesis's samples)." if ratio else "."))
    md.append("")


def section_tables_4_3_to_4_5(out, ref, md):
    d = os.path.join(out, "t4_3-4_5")
    res = load(os.path.join(d, "results.json"))
    md.append("## Tables 4.3–4.5: every feature × classifier on D1–D11 (4.5.2)\n")
    md.append("grasp-ml (ten-fold CV on balanced simulated data; rate [95 % Agresti–Coull]; **best** / *worst* per row "
              "where the intervals do not overlap):\n")
    md.append(read(os.path.join(d, "summary.md")))
    md.append("\n<details><summary>Full matrix (Tables 4.4–4.5 layout)</summary>\n\n" + read(os.path.join(d, "matrix.md")) +
              "\n</details>\n")
    if res:
        not_computed(res, ref, md)
    md.append(thesis_table(ref, "4.3"))
    md.append("<details><summary>Thesis Tables 4.4–4.5</summary>\n\n" + thesis_table(ref, "4.4") + "\n" +
              thesis_table(ref, "4.5") + "\n</details>\n")
    if res:
        rates = cell_rates(res)
        ours_c, n_units = best_by(rates, 2)
        ours_f, _ = best_by(rates, 1)
        th_c, th_rows, th_f, th_sets = thesis_wins(ref)
        ours_top = top_of({CLASSIFIERS.get(k, k): v for k, v in ours_c.items()})
        th_top = top_of(th_c)
        agree = set(ours_top.split(", ")) & set(th_top.split(", "))
        md.append(f"**Comparison.** Best classifier per data set in grasp-ml: {ours_top} "
                  f"({', '.join(f'{CLASSIFIERS.get(k, k)} {v}' for k, v in sorted(ours_c.items()))} of {n_units} sets, "
                  f"ties counted for each). In the thesis's Tables 4.4–4.5, the highest printed rate per row (feature × "
                  f"data set) is most often {th_top} ({', '.join(f'{k} {v}' for k, v in sorted(th_c.items()))} of "
                  f"{th_rows} rows). " + ("These agree." if agree else "These **disagree**.") + "\n")
        md.append(f"Best feature per data set in grasp-ml: {top_of(ours_f)}; in the thesis: {top_of(th_f)} "
                  f"(of {th_sets} sets).\n")
        mean = {}
        for (u, f, c), v in rates.items():
            mean.setdefault(CLASSIFIERS.get(c, c), []).append(v)
        md.append("Mean rate per classifier over all cells (grasp-ml): " +
                  ", ".join(f"{k} {100 * sum(v) / len(v):.1f} %" for k, v in sorted(mean.items())) + ".\n")
    md.append(thesis_findings(ref, "4.3") + thesis_findings(ref, "4.4") + thesis_findings(ref, "4.5"))
    hist = os.path.join(d, "histograms")
    pngs = sorted(f for f in os.listdir(hist) if f.endswith(".png")) if os.path.isdir(hist) else []
    if not pngs:
        missing.append(hist + "/*.png")
    md.append("\n### Fig. 4.15: log-likelihood-ratio histograms\n")
    for p in pngs[:4]:
        md.append(f"![{p}](t4_3-4_5/histograms/{p})\n")
    md.append("\n### Fig. 4.11: rate of each single moment feature (D1)\n")
    if need(os.path.join(out, "fig_4_11", "rates.png")):
        md.append("![Fig. 4.11](fig_4_11/rates.png)\n")


def matrix_section(out, ref, md, key, folder, title, protocol_note):
    d = os.path.join(out, folder)
    md.append(f"## Table {key}: {title}\n")
    md.append(f"grasp-ml ({protocol_note}):\n")
    md.append(read(os.path.join(d, "matrix.md")))
    md.append(thesis_table(ref, key))
    res = load(os.path.join(d, "results.json"))
    if res:
        rates = cell_rates(res)
        if rates:
            vals = list(rates.values())
            md.append(f"grasp-ml: mean rate {100 * sum(vals) / len(vals):.1f} % over {len(vals)} cells, "
                      f"range {100 * min(vals):.1f}–{100 * max(vals):.1f} %.\n")
    t = ref["tables"].get(key, {})
    tv = [v for r in t.get("rows", []) for v in (r.get("values") or []) if isinstance(v, (int, float))]
    if tv:
        md.append(f"Thesis: mean of the printed values {sum(tv) / len(tv):.1f}, range {min(tv):.1f}–{max(tv):.1f}.\n")
    md.append(thesis_findings(ref, key))
    return res


def curve_section(out, ref, md):
    res = matrix_section(out, ref, md, "4.6", "t4_6", "learning curve (4.5.3)",
                         "same object set for training and testing, balanced training sets of the given sizes")
    if res:
        by_size = {}
        for c in res["cells"]:
            if c.get("status") == "ok" and c.get("n"):
                size = c.get("train_size") or c.get("part") or c["unit"]
                by_size.setdefault(str(size), []).append(c["correct"] / c["n"])
        if by_size:
            md.append("grasp-ml rate by curve unit: " +
                      ", ".join(f"{k}: {100 * sum(v) / len(v):.1f} %" for k, v in by_size.items()) + ".\n")
        # The thesis's finding (line 968): from 100 samples on, larger training
        # sets are not significantly better. Pooled counts per size, both classifiers.
        def size_of(c):
            m = re.search(r"n=(\d+)", str(c.get("unit", "")))
            return int(m.group(1)) if m else None
        pooled = pooled_counts(res["cells"], size_of)
        if 100 in pooled and max(pooled) > 100:
            big = max(pooled)
            r1, r2 = pooled[100][0] / pooled[100][1], pooled[big][0] / pooled[big][1]
            (lo1, hi1), (lo2, hi2) = agresti_coull(*pooled[100]), agresti_coull(*pooled[big])
            overlap = lo1 <= hi2 and lo2 <= hi1
            md.append(f"With 100 training samples grasp-ml reaches {100 * r1:.1f} % [{100 * lo1:.1f}, {100 * hi1:.1f}], "
                      f"with {big} {100 * r2:.1f} % [{100 * lo2:.1f}, {100 * hi2:.1f}] (pooled over the classifiers): "
                      + ("the intervals overlap, so above 100 samples the gain is not significant here either; "
                         "this **agrees** with the thesis.\n" if overlap else
                         "the intervals do not overlap, so larger sets still help here; this **disagrees** with the "
                         "thesis's finding for the cylinder.\n"))


def continuous_rates(path):
    j = load(path)
    if not j:
        return None, {}
    return j, {m["method"]: m for m in j["methods"]}


def fp(m):
    return m["confusion"]["rates"]["unstable"][0]  # unstable grasps decided stable


def continuous_section(out, ref, md):
    md.append("## Tables 4.11–4.15: continuous stability, D8 (4.5.4)\n")
    md.append(read(os.path.join(out, "t4_11-4_15", "continuous.md")))
    for k in ("4.11", "4.12", "4.13", "4.14", "4.15"):
        md.append(thesis_table(ref, k))
    j, m = continuous_rates(os.path.join(out, "t4_11-4_15", "continuous.json"))
    if m:
        none, mean, expo = m.get("none"), m.get("mean"), m.get("exponential")
        md.append(f"**Comparison.** grasp-ml false-positive rate (unstable decided stable): no filter {fp(none):.2f}, "
                  f"mean filter {fp(mean):.2f}, exponential {fp(expo):.2f}, last sample {fp(m['last']):.2f}. ")
        t14, t12 = ref["tables"]["4.14"], ref["tables"]["4.12"]
        th_none = t14["rows"][1]["values"][0]
        th_mean = t12["rows"][1]["values"][0]
        ours_better = fp(mean) <= fp(none)
        th_better = th_mean <= th_none
        md.append(f"Thesis D1: no filter {th_none:.2f}, mean filter {th_mean:.2f}. Filtering "
                  f"{'reduces' if ours_better else 'does not reduce'} false positives in grasp-ml and "
                  f"{'reduces' if th_better else 'does not reduce'} them in the thesis: "
                  f"{'these agree' if ours_better == th_better else 'these **disagree**'}.\n")
        t15 = ref["tables"]["4.15"]["rows"][0]["values"]
        md.append(f"Table 4.15 (fraction of the grasp observed at a stable decision): grasp-ml mean filter "
                  f"{100 * mean['mean_fraction_at_stable_decision']:.1f} %, exponential "
                  f"{100 * expo['mean_fraction_at_stable_decision']:.1f} %, no filter "
                  f"{100 * none['mean_fraction_at_stable_decision']:.1f} %; thesis {t15[0]} %, {t15[1]} %, {t15[2]} %.\n")
        for p in j.get("plots", []):
            rel = os.path.relpath(p, out) if os.path.isabs(p) else os.path.join("t4_11-4_15", "plots", os.path.basename(p))
            if need(os.path.join(out, rel)):
                md.append(f"![Figs 4.6–4.7]({rel})\n")
        if not j.get("plots"):
            missing.append("t4_11-4_15/plots")
    for k in ("4.11", "4.12", "4.13", "4.14", "4.15"):
        md.append(thesis_findings(ref, k))


def session_section(out, ref, md):
    md.append("## Table 4.16: train on session 1, test on session 2 (sensor drift)\n")
    md.append("Session S2 was recorded with the sensor gain lowered by 15 %, a 40-count offset and further drift "
              "(`--set sensor.session_gain=0.85 --set sensor.session_offset=40 --drift -0.2`); the same-session "
              "baseline is cross-validation within S2.\n\n")
    md.append(read(os.path.join(out, "t4_16", "continuous.md")))
    md.append(thesis_table(ref, "4.16"))
    _, cross = continuous_rates(os.path.join(out, "t4_16", "continuous.json"))
    _, same = continuous_rates(os.path.join(out, "t4_16_same", "continuous.json"))
    if cross and same:
        md.append("**Comparison.** grasp-ml false-positive rate, same session (CV) → other session: " +
                  ", ".join(f"{k} {fp(same[k]):.2f} → {fp(cross[k]):.2f}" for k in ("none", "mean", "exponential")) +
                  "; accuracy " + ", ".join(f"{k} {same[k]['confusion']['accuracy']:.2f} → "
                                            f"{cross[k]['confusion']['accuracy']:.2f}" for k in ("none", "mean", "exponential")) +
                  ". ")
        rises = all(fp(cross[k]) > fp(same[k]) for k in ("mean", "exponential"))
        md.append("The thesis reports false positives rising from 0.21–0.28 (same session) to 0.38–0.46 (other "
                  f"session). In grasp-ml they {'rise too: this agrees' if rises else 'do **not** rise: this disagrees'}.\n")
    md.append(thesis_findings(ref, "4.16"))


def agresti_coull(correct, n, z=1.959963984540054):
    nt = n + z * z
    pt = (correct + z * z / 2) / nt
    h = z * (pt * (1 - pt) / nt) ** 0.5
    return max(0.0, pt - h), min(1.0, pt + h)


def drift_section(out, md):
    md.append("## Drift between sessions and its compensation (thesis chapter 6; grasp-ml issue 14)\n")
    md.append("The thesis names sensor drift its biggest practical problem and answered it by recording new training "
              "grasps. grasp-ml measures it (`grasp-ml drift`) and offers compensations that need no new labels.\n\n")
    d = os.path.join(out, "drift")
    j = load(os.path.join(d, "drift.json"))
    if j is not None:
        md.append(read(os.path.join(d, "drift.md")) + "\n")
        pngs = sorted(f for f in os.listdir(d) if f.endswith(".png")) if os.path.isdir(d) else []
        if not pngs:
            missing.append(d + "/heatmap_*.png")
        for p in pngs:
            md.append(f"![{p}](drift/{p})\n")
    md.append("\nSingle-shot rates, SVM on moments, trained on session S1 and tested on S2, one row per compensation:\n\n")
    md.append(read(os.path.join(out, "drift_eval", "matrix.md")))
    md.append("\nSame session (ten-fold within S2):\n\n" + read(os.path.join(out, "drift_same", "matrix.md")))
    cross, same = load(os.path.join(out, "drift_eval", "results.json")), load(os.path.join(out, "drift_same", "results.json"))
    if cross and same:
        sc = [c for c in same["cells"] if c.get("status") == "ok"]
        if sc:
            lo, hi = agresti_coull(sc[0]["correct"], sc[0]["n"])
            rows = []
            for u, c in zip(cross["grid"]["units"], cross["cells"]):
                if c.get("status") == "ok":
                    rate = c["correct"] / c["n"]
                    rows.append((u["label"], rate, lo <= rate <= hi or rate > hi))
            if rows:
                best = max(rows, key=lambda r: r[1])
                md.append(f"\n**Comparison.** Same-session rate {100 * sc[0]['correct'] / sc[0]['n']:.1f} % "
                          f"[{100 * lo:.1f}, {100 * hi:.1f}]. Cross-session: " +
                          "; ".join(f"{lab} {100 * r:.1f} %{' (within or above the same-session interval)' if ok else ''}"
                                    for lab, r, ok in rows) +
                          f". The best is {best[0]}.\n")
    md.append("The per-session standardisation is transductive: it is fitted on the test session's unlabelled "
              "readings (docs/drift.md).\n")


def hierarchy_verdict(res, md):
    """Thesis line 1011: more specific knowledge (root → object → object +
    grasp) raises the rate, if not strongly. Pooled counts per level."""
    if not res:
        return
    def level_of(c):
        u = str(c.get("unit", ""))
        return "root" if u.endswith("/root") else "object class + strategy" if "strategy=" in u else "object class"
    levels = pooled_counts(res.get("cells", []), level_of)
    order = ["root", "object class", "object class + strategy"]
    if not all(levels.get(k) for k in order):
        return
    r = {k: levels[k][0] / levels[k][1] for k in order}
    rising = r["root"] <= r["object class"] <= r["object class + strategy"]
    md.append("Pooled over the nodes of each level, grasp-ml: " +
              ", ".join(f"{k} {100 * v:.1f} %" for k, v in r.items()) + ". The thesis finds the rate rising with more "
              "specific knowledge (75.3 → 76.5 → 77.5 %); " +
              ("so does grasp-ml: this **agrees**.\n" if rising else "grasp-ml's does not rise at every level: "
               "this **disagrees**.\n"))


def gp_section(out, ref, md):
    md.append("## Fig. 5.9: exact GP vs FITC on the recorded pose grid (5.3.2)\n")
    d = os.path.join(out, "fig_5_9")
    rows = []
    if need(os.path.join(d, "gp_eval.csv")):
        rows = list(csv.DictReader(open(os.path.join(d, "gp_eval.csv"))))
        if rows:
            cols = list(rows[0].keys())
            md.append("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
            for r in rows:
                md.append("| " + " | ".join(r[c] for c in cols) + " |\n")
    if need(os.path.join(d, "gp_eval_hist.png")):
        md.append("\n![Fig. 5.9](fig_5_9/gp_eval_hist.png)\n")
    md.append("The thesis shows this comparison as histograms of prediction errors (Fig. 5.9) without a table.\n")
    rm = {r["method"]: float(r["rmse"]) for r in rows if r.get("output") == "all_measurements"}
    if {"exact", "fitc33", "fitc5"} <= set(rm):
        order = rm["exact"] <= rm["fitc33"] <= rm["fitc5"]
        md.append(f"RMSE over the joint outputs: exact {rm['exact']:.3f}, FITC 33 % {rm['fitc33']:.3f}, FITC 5 % "
                  f"{rm['fitc5']:.3f} rad. In the thesis the approximations lose accuracy as the inducing set "
                  "shrinks (exact best, FITC with few inducing points worst); here "
                  + ("the same order holds: this **agrees**.\n" if order else
                     "that order does not hold everywhere: this **disagrees**"
                     + (" (FITC 33 % is slightly better than the exact GP; with one optimiser run of at most 40 "
                        "evaluations per GP, neither fit need have converged)" if rm["fitc33"] < rm["exact"] else "") + ".\n"))


def plan_section(out, ref, md):
    md.append("## Fig. 5.5 and Table 5.1: probabilistic grasping (5.3)\n")
    run = load(os.path.join(out, "fig_5_5", "run.json"))
    if need(os.path.join(out, "fig_5_5", "posterior_panels.png")):
        md.append("![Fig. 5.5](fig_5_5/posterior_panels.png)\n\n")
    if run:
        md.append("Fig. 5.5 run (2-D object `rect6x2`): posterior θ s.d. per grasp " +
                  ", ".join(f"{g['posterior_sd'][2]:.2f}°" for g in run["grasps"]) + "; stable: " +
                  ", ".join("yes" if g["stable"] else "no" for g in run["grasps"]) + ".\n\n")
    md.append("grasp-ml (fraction of runs with a stable grasp after k grasps, 95 % Agresti–Coull):\n\n")
    md.append(read(os.path.join(out, "table_5_1.md")))
    md.append(thesis_table(ref, "5.1"))
    b = load(os.path.join(out, "table_5_1.json"))
    if b:
        rising = []
        for s in b["series"]:
            fr = [g["fraction"] for g in s["grasps"]]
            rising.append(fr[-1] >= fr[0])
            md.append(f"- grasp-ml {s['object']} ({s['objective']}): " + " → ".join(f"{x:.2f}" for x in fr) + "\n")
        md.append(f"\nIn the thesis the fraction grows with the number of grasps for every object; in grasp-ml it "
                  f"grows (last ≥ first) in {sum(rising)} of {len(rising)} series"
                  f"{' (agrees)' if all(rising) else ' (partly **disagrees**)'}. The objects differ: grasp-ml plans on "
                  "its analytic objects (configs/plan.json), the thesis on GP models of a cube, cylinder, two mugs and "
                  "a pitcher.\n")
    md.append("\n### Table 5.1 with the grasps executed in MuJoCo\n\n")
    md.append("GP object models fitted on a pose grid of each simulated object (sim:3f top grasps, "
              "`gp fit --outputs joints,stability`), planned on with configs/plan_sim.json and executed by the "
              "simulated hand (`plan bench --world sim:3f`): T* are the hand's joints at the end of closing, the "
              "outcome is the lift test of `record` without its ±90° rotations (configs/plan_sim.json, docs/plan.md).\n\n")
    md.append(read(os.path.join(out, "table_5_1_sim.md")))
    b = load(os.path.join(out, "table_5_1_sim.json"))
    if b:
        rising = []
        for s in b["series"]:
            fr = [g["fraction"] for g in s["grasps"]]
            rising.append(fr[-1] >= fr[0])
            md.append(f"- grasp-ml in MuJoCo, {s['object']}: " + " → ".join(f"{x:.2f}" for x in fr) +
                      f" ({b['runs']} runs)\n")
        md.append(f"\nThe fraction grows (last ≥ first) in {sum(rising)} of {len(rising)} objects"
                  f"{' (agrees with the thesis)' if all(rising) else ' (partly **disagrees** with the thesis)'}"
                  f"{'; with this few runs the intervals overlap and the comparison is only a smoke test' if b['runs'] < 20 else ''}.\n")
    md.append(thesis_findings(ref, "5.1"))


def action_section(out, md):
    md.append("## Chapter 3: one abstract action on two embodiments, failure detection (Fig. 3.14)\n")
    rows = []
    for name, label in (("3f", "kin:3f"), ("pjg", "kin:pjg"), ("fail", "kin:pjg, object 3× heavier than declared")):
        s = load(os.path.join(out, "ch3", f"summary_{name}.json"))
        if s:
            rows.append(f"| {label} | {s.get('end_state')} | {s.get('duration')} s | {len(s.get('fallbacks', []))} |")
    md.append("| platform | end state | duration | translation fall-backs |\n|---|---|---|---|\n" + "\n".join(rows) + "\n\n")
    for name in ("run_3f", "run_pjg", "run_fail"):
        if need(os.path.join(out, "ch3", name + ".png")):
            md.append(f"![{name}](ch3/{name}.png)\n")
    md.append("\nThe same XML (configs/actions/pick_and_place.xml) runs on both platforms through their translators; "
              "with the heavier object the grasp is lost during transport and the state machine ends in its failure "
              "state, as in the thesis's Fig. 3.14.\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--mode", default="full")
    ap.add_argument("--seed", default="1")
    ap.add_argument("--reference", required=True)
    ap.add_argument("--publish", help="copy the report and its plots into this folder")
    a = ap.parse_args()
    ref = json.load(open(a.reference))
    out = a.out
    timing = {}
    if os.path.exists(os.path.join(out, "timing.tsv")):
        for line in open(os.path.join(out, "timing.tsv")):
            k, v = line.rstrip("\n").split("\t")
            timing[k] = int(v)
    # Recording time of every data set (data/NAME.h5.seconds, written when it
    # was recorded): a run that reused data sets from an earlier start of the
    # same run still reports the whole cost.
    # A set is reused when its time was written before this start (the script
    # rewrites data/params.txt when it starts).
    data_seconds, reused = {}, {}
    ddir = os.path.join(out, "data")
    started = os.path.getmtime(os.path.join(ddir, "params.txt")) if os.path.exists(os.path.join(ddir, "params.txt")) \
        else float("inf")
    if os.path.isdir(ddir):
        for name in sorted(os.listdir(ddir)):
            if name.endswith(".h5.seconds"):
                path = os.path.join(ddir, name)
                key = name[:-len(".h5.seconds")]
                data_seconds[key] = int(open(path).read().strip())
                if os.path.getmtime(path) < started:
                    reused[key] = data_seconds[key]
    recorded_now = sum(v for k, v in timing.items() if k.startswith('record'))
    try:
        commit = subprocess.run(["git", "-C", os.path.dirname(os.path.abspath(__file__)), "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = "?"
    md = ["# grasp-ml reproduces the thesis: results report\n",
          f"Command: `scripts/reproduce-thesis.sh{' --quick' if a.mode == 'quick' else ''} --seed {a.seed}` · "
          f"commit {commit} · machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()} · "
          f"run time {timing.get('total', '?')} s (recording {recorded_now} s)"
          + (f"; {', '.join(reused)} were recorded by an earlier start of the same run and reused "
             f"({sum(reused.values())} s), so recording took {recorded_now + sum(reused.values())} s in all"
             if reused else "") + " · generated "
          f"{datetime.datetime.utcnow().strftime('%Y-%m-%d %H:%M UTC')}.\n",
          "Every grasp-ml number below comes from this run's output files; the thesis's numbers come from "
          "scripts/thesis_reference.json (read from the thesis text, with its line numbers). The data are recorded "
          "with grasp-ml's MuJoCo hands (`sim:3f` ≈ SDH for D1–D5, `sim:pjg` ≈ WRT-102 for D6–D11), mirroring the "
          "thesis's data sets, not the thesis's real recordings: simulated taxels have no hysteresis and the objects "
          "are rigid, so absolute rates differ; what is compared is the shape of each result. Nothing is tuned to "
          "match the thesis." + (" **This is the quick version** (few grasps per set, 3 folds): its intervals are "
                                  "wide and it shows that every experiment runs, not what the full run finds."
                                  if a.mode == "quick" else "") + "\n"]
    section_tables_4_3_to_4_5(out, ref, md)
    curve_section(out, ref, md)
    matrix_section(out, ref, md, "4.7", "t4_7", "unknown objects (leave one object out)",
                   "moments + joints; each object left out in turn, trained on the others")
    matrix_section(out, ref, md, "4.8", "t4_8", "train on one object (cylinder), test on the others",
                   "moments + joints")
    res49 = matrix_section(out, ref, md, "4.9", "t4_9", "knowledge hierarchy (root → object class → class + strategy)",
                           "AdaBoost, moments + joints; one classifier per node")
    hierarchy_verdict(res49, md)
    matrix_section(out, ref, md, "4.10", "t4_10", "trained on primitive shapes, tested on natural objects",
                   "moments + joints; trained on box, cylinder and sphere, tested on the bottle and the sauce bottle")
    continuous_section(out, ref, md)
    session_section(out, ref, md)
    drift_section(out, md)
    gp_section(out, ref, md)
    plan_section(out, ref, md)
    action_section(out, md)
    if timing:
        md.append("## Run time per step\n\n| step | seconds |\n|---|---|\n" +
                  "".join(f"| {k} | {v} |\n" for k, v in timing.items()))
    if data_seconds:
        md.append("## Recording time per data set\n\n| data set | seconds |\n|---|---|\n" +
                  "".join(f"| {k} | {v} |\n" for k, v in data_seconds.items()))
    text = "\n".join(md)
    with open(os.path.join(out, "README.md.tmp"), "w") as f:
        f.write(text)
    os.replace(os.path.join(out, "README.md.tmp"), os.path.join(out, "README.md"))
    if a.publish:
        for root, _, files in os.walk(out):
            for fn in files:
                if fn.endswith((".png", ".md", ".csv")) and "/data" not in root and "/cache" not in root:
                    src = os.path.join(root, fn)
                    dst = os.path.join(a.publish, os.path.relpath(src, out))
                    os.makedirs(os.path.dirname(dst), exist_ok=True)
                    shutil.copy(src, dst)
    if missing:
        print("reproduce_report: missing outputs:\n  " + "\n  ".join(missing), file=sys.stderr)
        return 1
    print(f"reproduce_report: wrote {os.path.join(out, 'README.md')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
