"""End-to-end tests of `grasp-ml ingest` and `grasp-ml info` for grasps.h5,
through the real binary: every input kind, merging, pipes, h5py reading as
docs/data-format.md says, each bad-input case, and killed appends."""
import csv
import json
import os
import random
import re
import signal
import subprocess
import sys
import time
import unittest

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import BIN, SRC, CliTest, run  # noqa: E402

TAX = [f"{s}_{i}" for s in ("left", "right") for i in range(84)]


def long_rows(n_seq=3, T=4, seed=1, label_of=lambda g: "stable" if g % 2 else "unstable"):
    rnd = random.Random(seed)
    rows = []
    for g in range(n_seq):
        for t in range(T):
            rows.append({"sequence": f"g{g}", "time": round(t * 0.01, 4), "label": label_of(g), "object": "box",
                         "strategy": "side", "opening": 50 - t,
                         **{c: rnd.randint(0, 4095) for c in TAX}})
    return rows


def write_csv(path, rows, header=None):
    header = header or list(rows[0].keys())
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([r.get(h, "") for h in header])
    return path


def jsonl_sequence(i, T=3, seed=0, nested=False, label="stable"):
    rnd = random.Random(seed + i)
    samples = []
    for t in range(T):
        left = [rnd.randint(0, 4095) for _ in range(84)]
        right = [rnd.randint(0, 4095) for _ in range(84)]
        if nested:
            left = [left[r * 6:(r + 1) * 6] for r in range(14)]
        samples.append({"time": t * 0.01, "tactile": {"left": left, "right": right}, "joints": {"opening": 40.0 - t}})
    return {"id": f"s{i}", "label": label, "object": "cylinder", "object_class": "cylinder", "strategy": "top",
            "samples": samples}


class IngestInputs(CliTest):
    def test_long_csv_round_trip_and_info(self):
        rows = long_rows()
        src = write_csv(self.path("long.csv"), rows)
        out = self.path("g.h5")
        run("ingest", src, "--mapping", os.path.join(SRC, "configs/ingest/long_csv.json"), "-o", out, check=0)
        d = self.info_json(out)
        self.assertEqual(d["kind"], "grasps")
        self.assertEqual(d["sequences"], 3)
        self.assertEqual(d["samples"], 12)
        self.assertEqual(d["labels"], {"stable": 1, "unstable": 2, "unlabelled": 0})
        self.assertEqual(d["objects"], {"box": 3})
        self.assertEqual(d["sessions"], {"long": 3})
        self.assertEqual(d["sequence_length"]["min"], 4)
        self.assertEqual(d["hand"]["name"], "wrt102")
        text = run("info", out, check=0).stdout
        self.assertRegex(text, r"sequences: 3\s+samples: 12")
        self.assertRegex(text, r"left\s+14x6")
        # Values arrive exactly (they are small integers, exact in float32).
        with h5py.File(out, "r") as f:
            left = f["samples/tactile/left"][:]
            self.assertEqual(left.shape, (12, 14, 6))
            want = np.array([[r[f"left_{i}"] for i in range(84)] for r in rows], dtype=np.float32).reshape(12, 14, 6)
            np.testing.assert_array_equal(left, want)
            np.testing.assert_array_equal(f["samples/joints"][:, 0], [r["opening"] for r in rows])
            self.assertEqual(list(f["sequences/label"][:]), [0, 1, 0])

    def test_wide_csv_one_sample_per_grasp(self):
        with open(os.path.join(SRC, "configs/hands/sdh_sim.json")) as f:
            hand = json.load(f)
        taxels = [f"{s['name']}_r{r}_c{c}" for s in hand["sensors"] for r in range(s["rows"]) for c in range(s["cols"])]
        joints = [j["name"] for j in hand["joints"]]
        header = ["grasp", "stable", "object", "approach", "force"] + taxels + joints
        rnd = random.Random(3)
        rows = [dict(grasp=f"w{i}", stable=i % 2, object="bottle", approach="side", force=1.5 * i,
                     **{t: rnd.random() for t in taxels}, **{j: rnd.uniform(-1, 1) for j in joints}) for i in range(5)]
        src = write_csv(self.path("wide.csv"), rows, header)
        out = self.path("w.h5")
        run("ingest", src, "-m", os.path.join(SRC, "configs/ingest/wide_csv.json"), "-o", out, check=0)
        d = self.info_json(out)
        self.assertEqual((d["sequences"], d["samples"]), (5, 5))
        self.assertEqual(d["strategies"], {"side": 5})
        with h5py.File(out, "r") as f:
            extra = [json.loads(e) for e in f["sequences/extra"][:]]
            self.assertEqual([e["force"] for e in extra], [1.5 * i for i in range(5)])
            img = f["samples/tactile/thumb_distal"][2]
            want = np.array([[rows[2][f"thumb_distal_r{r}_c{c}"] for c in range(6)] for r in range(12)], np.float32)
            np.testing.assert_array_equal(img, want)

    def test_jsonl_sequence_and_sample_lines_merge(self):
        a = self.path("a.jsonl")
        with open(a, "w") as f:
            for i in range(3):
                f.write(json.dumps(jsonl_sequence(i, nested=(i == 1))) + "\n")
        b = self.path("b.jsonl")
        with open(b, "w") as f:
            seq = jsonl_sequence(7, T=4, label="unstable")
            for s in seq["samples"]:
                f.write(json.dumps({"sequence": "p7", "label": "unstable", "object": "sphere", **s,
                                    "joints": [s["joints"]["opening"]]}) + "\n")
        out = self.path("m.h5")
        run("ingest", a, b, "--hand", "wrt102", "-o", out, check=0)
        d = self.info_json(out)
        self.assertEqual(d["sequences"], 4)
        self.assertEqual(d["samples"], 3 * 3 + 4)
        self.assertEqual(d["sessions"], {"a": 3, "b": 1})
        self.assertEqual(d["labels"]["unstable"], 1)
        with h5py.File(out, "r") as f:
            # nested [[row]...] and flat arrays mean the same row-major image
            s1 = jsonl_sequence(1, nested=True)["samples"][0]["tactile"]["left"]
            np.testing.assert_array_equal(f["samples/tactile/left"][3], np.array(s1, np.float32))

    def test_same_input_gives_byte_identical_files(self):
        src = write_csv(self.path("long.csv"), long_rows())
        env = {"SOURCE_DATE_EPOCH": "1355314500"}
        run("ingest", src, "--hand", "wrt102", "-o", self.path("a.h5"), env=env, check=0)
        time.sleep(1.1)
        run("ingest", src, "--hand", "wrt102", "-o", self.path("b.h5"), env=env, check=0)
        self.assertEqual(open(self.path("a.h5"), "rb").read(), open(self.path("b.h5"), "rb").read())
        self.assertEqual(self.info_json(self.path("a.h5"))["provenance"]["created"], "2012-12-12T12:15:00Z")

    def test_pipes_stdin_to_stdout(self):
        lines = "".join(json.dumps(jsonl_sequence(i)) + "\n" for i in range(2))
        p = subprocess.run(f"'{BIN}' ingest - --hand wrt102 -o - | '{BIN}' info - --json", shell=True,
                           input=lines, capture_output=True, text=True, env={**os.environ})
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(json.loads(p.stdout)["sequences"], 2)

    def test_h5py_snippet_in_docs_runs(self):
        src = write_csv(self.path("long.csv"), long_rows())
        out = self.path("g.h5")
        run("ingest", src, "--hand", "wrt102", "-o", out, check=0)
        doc = open(os.path.join(SRC, "docs/data-format.md")).read()
        block = re.search(r"## Reading it with h5py\s+```python\n(.*?)```", doc, re.S).group(1)
        p = subprocess.run(["/usr/bin/python3", "-c", block], env={**os.environ, "GRASPS": out},
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("g0 0 (4,) (4, 1)", p.stdout)


class IngestBadInput(CliTest):
    """Each case: exit 1 (data) or 2 (usage), a message naming file and line, no output left."""

    def bad_csv(self, mutate, pattern, code=1, header=None):
        rows = long_rows()
        header = header or list(rows[0].keys())
        mutate(rows, header)
        src = write_csv(self.path("bad.csv"), rows, header)
        p = self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("out.h5")], code, pattern)
        self.assertNoLeftovers("out.h5")
        return p

    def test_wrong_column_count(self):
        src = write_csv(self.path("bad.csv"), long_rows())
        lines = open(src).read().splitlines()
        lines[3] += ",17"
        open(src, "w").write("\n".join(lines) + "\n")
        self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("o.h5")], 1,
                         r"bad\.csv:4: expected 174 columns as in the header, got 175")
        self.assertNoLeftovers("o.h5")

    def test_non_numeric_taxel(self):
        self.bad_csv(lambda r, h: r[5].update(left_7="abc"), r"bad\.csv:7: column 'left_7': 'abc' is not a finite number")

    def test_nan_and_inf_taxels(self):
        self.bad_csv(lambda r, h: r[2].update(right_0="nan"), r"bad\.csv:4: column 'right_0': 'nan' is not a finite number")
        self.bad_csv(lambda r, h: r[2].update(opening="inf"), r"bad\.csv:4: column 'opening': 'inf' is not a finite")

    def test_missing_taxel_column_and_extra_taxel_column(self):
        self.bad_csv(lambda r, h: h.remove("left_83"), r"bad\.csv:1: header has no column 'left_83' for sensor 'left' taxel 83")
        self.bad_csv(lambda r, h: h.append("right_84"), r"bad\.csv:1: header has taxel column 'right_84' but sensor 'right' has only 84 taxels \(14x6\)")

    def test_unknown_label_and_changing_label(self):
        self.bad_csv(lambda r, h: [x.update(label="wobbly") for x in r if x["sequence"] == "g1"],
                     r"bad\.csv:6: unknown label 'wobbly'")
        self.bad_csv(lambda r, h: r[1].update(label="stable"), r"bad\.csv:3: label of sequence 'g0' changes")

    def test_timestamps_backwards(self):
        self.bad_csv(lambda r, h: r[2].update(time=-1), r"bad\.csv:4: timestamp -1 goes backwards in sequence 'g0'")

    def test_non_contiguous_sequence(self):
        self.bad_csv(lambda r, h: r.append(dict(r[0])), r"bad\.csv:14: rows of sequence 'g0' are not contiguous")

    def test_jsonl_cases(self):
        cases = [
            ({**jsonl_sequence(0), "samples": []}, r"a\.jsonl:1: sequence 's0' has no samples"),
            ({**jsonl_sequence(0), "label": "maybe"}, r"a\.jsonl:1: unknown label \"maybe\""),
        ]
        s = jsonl_sequence(0)
        s["samples"][1]["tactile"]["thumb"] = [0] * 84
        cases.append((s, r"a\.jsonl:1 \(sample 1\): unknown sensor 'thumb' \(hand 'wrt102' has: left, right\)"))
        s = jsonl_sequence(0)
        s["samples"][2]["tactile"]["right"] = [0] * 83
        cases.append((s, r"a\.jsonl:1 \(sample 2\): sensor 'right': 83 taxel values, expected 84 \(14x6\)"))
        s = jsonl_sequence(0)
        s["samples"][0]["joints"] = {"opening": 1, "wrist": 2}
        cases.append((s, r"unknown joint 'wrist'"))
        s = jsonl_sequence(0)
        s["samples"][2]["time"] = -5
        cases.append((s, r"a\.jsonl:1 \(sample 2\): timestamp -5\.0+ goes backwards"))
        for seq, pattern in cases:
            with self.subTest(pattern=pattern):
                src = self.path("a.jsonl")
                open(src, "w").write(json.dumps(jsonl_sequence(9)) + "\n" + json.dumps(seq) + "\n")
                # the good first line moves the bad one to line 2
                self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("o.h5")], 1,
                                 pattern.replace(r"a\.jsonl:1", r"a\.jsonl:2"))
                self.assertNoLeftovers("o.h5")
        src = self.path("b.jsonl")
        open(src, "w").write('{"id": "x", "samples": [\n')
        self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("o.h5")], 1, r"b\.jsonl:1: not valid JSON")

    def test_nan_in_jsonl_is_rejected(self):
        src = self.path("n.jsonl")
        line = json.dumps(jsonl_sequence(0)).replace('"opening": 40.0', '"opening": NaN', 1)
        open(src, "w").write(line + "\n")
        self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("o.h5")], 1, r"n\.jsonl:1")

    def test_failed_ingest_keeps_existing_output(self):
        good = write_csv(self.path("good.csv"), long_rows())
        out = self.path("keep.h5")
        run("ingest", good, "--hand", "wrt102", "-o", out, check=0)
        before = open(out, "rb").read()
        rows = long_rows()
        rows[4]["left_0"] = "x"
        bad = write_csv(self.path("bad.csv"), rows)
        self.assertFails(["ingest", bad, "--hand", "wrt102", "-o", out], 1, r"bad\.csv:6")
        self.assertEqual(open(out, "rb").read(), before)
        self.assertNoLeftovers()

    def test_usage_errors(self):
        src = write_csv(self.path("g.csv"), long_rows())
        self.assertFails(["ingest", src, "-o", self.path("o.h5")], 2, r"no hand spec")
        self.assertFails(["ingest", src, "--hand", "wrt120", "-o", self.path("o.h5")], 2,
                         r"unknown hand 'wrt120' \(did you mean 'wrt102'\?\)")
        self.assertFails(["ingest", src, "--hand", "wrt102"], 2, r"--output is required")
        self.assertFails(["ingets"], 2, r"unknown command 'ingets' \(did you mean 'ingest'\?\)")
        self.assertFails(["ingest", src, "--hand", "wrt102", "-o", self.path("nofolder/o.h5")], 1,
                         r"folder .* does not exist")
        m = self.write("m.json", json.dumps({"hand": "wrt102", "sensors": {"thumb": "t{index}"}}))
        self.assertFails(["ingest", src, "-m", m, "-o", self.path("o.h5")], 1, r"unknown sensor 'thumb'")
        m = self.write("m2.json", json.dumps({"hand": "wrt102", "colums": {}}))
        self.assertFails(["ingest", src, "-m", m, "-o", self.path("o.h5")], 1,
                         r"m2\.json: unknown mapping key 'colums' \(did you mean 'columns'\?\)")
        self.assertNoLeftovers("o.h5")


class InfoBadFiles(CliTest):
    def test_other_schema_truncated_and_foreign_files(self):
        src = write_csv(self.path("g.csv"), long_rows(n_seq=40, T=30))
        good = self.path("good.h5")
        run("ingest", src, "--hand", "wrt102", "-o", good, check=0)
        v2 = self.path("v2.h5")
        open(v2, "wb").write(open(good, "rb").read())
        with h5py.File(v2, "r+") as f:
            f.attrs["schema_major"] = np.int64(2)
        self.assertFails(["info", v2], 1, r"v2\.h5: schema version 2\.0 is not supported; this grasp-ml reads schema 1\.x")
        other = self.path("other.h5")
        with h5py.File(other, "w") as f:
            f.attrs["format"] = "somebody/else"
        self.assertFails(["info", other], 1, r"other\.h5: HDF5 file of kind 'somebody/else'")
        cut = self.path("cut.h5")
        data = open(good, "rb").read()
        open(cut, "wb").write(data[: len(data) // 2])
        self.assertFails(["info", cut], 1, r"cut\.h5")
        txt = self.write("notes.txt", "hello")
        self.assertFails(["info", txt], 1, r"notes\.txt: not a grasp-ml file")
        self.assertFails(["info", self.path("missing.h5")], 1, r"missing\.h5: cannot open")
        # inconsistent contents: a committed count beyond the data
        bad = self.path("count.h5")
        open(bad, "wb").write(data)
        with h5py.File(bad, "r+") as f:
            f.attrs["sequence_count"] = np.int64(41)
        self.assertFails(["info", bad], 1, r"count\.h5:/sequences/offset: has 40 rows, expected at least 41")
        with h5py.File(bad, "r+") as f:  # found by fuzz_data_grasps_h5_structured: no allocation for the count
            f.attrs["sequence_count"] = np.int64(3928062464834396134)
        self.assertFails(["info", bad], 1, r"count\.h5:/sequences/offset: has 40 rows, expected at least 3928062464834396134")


class KilledAppend(CliTest):
    """An `ingest --append` killed with SIGKILL at random moments leaves every
    sequence it reported as written readable and intact."""

    def test_kill_during_append(self):
        rnd = random.Random(2026)
        out = self.path("rec.h5")
        seqs = [jsonl_sequence(i, T=20, seed=11) for i in range(400)]
        written = []
        for round_ in range(8):
            p = subprocess.Popen([BIN, "ingest", "-", "--append", "-v", "--hand", "wrt102", "-o", out],
                                 stdin=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))
            feed_from = len(written)
            # Write a burst of sequences, then kill at a random moment.
            n = rnd.randint(3, 25)
            try:
                for s in seqs[feed_from:feed_from + n]:
                    p.stdin.write(json.dumps(s) + "\n")
                p.stdin.flush()
            except BrokenPipeError:
                self.fail(f"round {round_}: appender died early: {p.communicate()[1]}")
            time.sleep(rnd.uniform(0.0, 0.25))
            p.kill()
            _, err = p.communicate()
            done = re.findall(r"appended (s\d+)", err)
            written += done
            d = self.info_json(out)
            self.assertGreaterEqual(d["sequences"], len(written), f"round {round_}: lost sequences")
            # The next appender may already have committed one more than it reported.
            with h5py.File(out, "r") as f:
                k = int(f.attrs["sequence_count"])
                ids = [x.decode() for x in f["sequences/id"][:k]]
                written = ids  # what is committed is what counts from here on
                off, ln = f["sequences/offset"][:k], f["sequences/length"][:k]
                for j, sid in enumerate(ids):
                    want = seqs[int(sid[1:])]["samples"]
                    left = f["samples/tactile/left"][off[j]:off[j] + ln[j]].reshape(ln[j], -1)
                    np.testing.assert_array_equal(left, np.array([s["tactile"]["left"] for s in want], np.float32))
        self.assertGreater(len(written), 0)


if __name__ == "__main__":
    unittest.main()
