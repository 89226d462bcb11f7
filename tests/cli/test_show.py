"""grasp-ml show: the tactile viewer writes a PNG laid out by the hand's view
positions, with the right colours, and refuses unknown sequences/times."""
import json
import os
import sys
import unittest

import matplotlib.image
import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from clitest import CliTest, run  # noqa: E402
from features_data import HAND, hand_variant, make_sequences  # noqa: E402


class ShowTest(CliTest):
    def grasps(self, hand, seqs, name="g.h5"):
        hp = self.write(name + ".hand.json", json.dumps(hand))
        jp = self.write(name + ".jsonl", "".join(json.dumps(s) + "\n" for s in seqs))
        run("ingest", jp, "--hand", hp, "-o", self.path(name), "-q", check=0)
        return self.path(name)

    def saturated_sequences(self, hand):
        seqs = make_sequences(hand, n=2, T=3)
        # Last sample: left pad at full scale, right pad empty.
        seqs[0]["samples"][-1]["tactile"]["left"] = [[100.0] * 4 for _ in range(5)]
        seqs[0]["samples"][-1]["tactile"]["right"] = [[0.0] * 3 for _ in range(4)]
        return seqs

    def test_renders_png_with_colormap(self):
        h5 = self.grasps(HAND, self.saturated_sequences(HAND))
        out = self.path("t.png")
        run("show", h5, "--sequence", "g00", "-o", out, "--px", "10", "--no-grid", check=0)
        img = matplotlib.image.imread(out)[:, :, :3]
        # viridis top (253, 231, 37) appears for the saturated pad, bottom (68, 1, 84) for the empty one.
        px = (img * 255).round().astype(int).reshape(-1, 3)
        def count(rgb):
            return int((np.abs(px - np.array(rgb)).sum(axis=1) <= 6).sum())
        self.assertGreaterEqual(count((253, 231, 37)), 20 * 100)  # 20 taxels of 10x10 px (+ colour bar)
        self.assertGreaterEqual(count((68, 1, 84)), 12 * 100)
        self.assertNoLeftovers()

    def test_time_index_and_layout(self):
        seqs = self.saturated_sequences(HAND)
        h5 = self.grasps(HAND, seqs)
        run("show", h5, "--sequence", "g00", "--time", "0", "-o", self.path("first.png"), check=0)
        run("show", h5, "--sequence", "g00", "-o", self.path("last.png"), check=0)
        a = matplotlib.image.imread(self.path("first.png"))
        b = matplotlib.image.imread(self.path("last.png"))
        self.assertEqual(a.shape, b.shape)
        self.assertFalse(np.array_equal(a, b))
        # Sensors stacked by view position (rows) give a taller image than side by side.
        stacked = hand_variant(sensors=[dict(HAND["sensors"][0], view=[0, 0]), dict(HAND["sensors"][1], view=[1, 0])])
        h5s = self.grasps(stacked, seqs, name="s.h5")
        run("show", h5s, "--sequence", "g00", "-o", self.path("stacked.png"), check=0)
        c = matplotlib.image.imread(self.path("stacked.png"))
        self.assertGreater(c.shape[0], b.shape[0])
        self.assertLess(c.shape[1], b.shape[1])

    def test_refusals(self):
        h5 = self.grasps(HAND, self.saturated_sequences(HAND))
        self.assertFails(["show", h5, "--sequence", "g0", "-o", self.path("x.png")], 2, r"no sequence 'g0'.*did you mean")
        self.assertFails(["show", h5, "--sequence", "g00", "--time", "9", "-o", self.path("x.png")], 2,
                         r"3 samples.*out of range")
        self.assertFails(["show", h5, "--sequence", "g00", "--time", "soon", "-o", self.path("x.png")], 2, r"--time")
        self.assertFails(["show", h5, "--sequence", "g00", "--colormap", "jett", "-o", self.path("x.png")], 2,
                         r"did you mean 'jet'")
        self.assertNoLeftovers("x.png")


if __name__ == "__main__":
    unittest.main()
