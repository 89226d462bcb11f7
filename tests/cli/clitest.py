"""Shared helpers for grasp-ml CLI tests: run the real binary, check exit codes
and messages, make temporary folders. Every test runs through the executable
that ctest passes in GRASPML_BIN."""
import json
import os
import re
import shutil
import subprocess
import tempfile
import unittest

BIN = os.environ.get("GRASPML_BIN", "grasp-ml")
SRC = os.environ.get("GRASPML_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
FIXTURES = os.path.join(SRC, "tests", "fixtures")
CONFIGS = os.path.join(SRC, "configs")


def run(*args, input=None, check=None, env=None, timeout=300, cwd=None):
    """Run grasp-ml with args; returns CompletedProcess with text stdout/stderr.
    check=N asserts the exit code is N."""
    e = dict(os.environ)
    e.setdefault("GRASPML_CONFIG_DIR", CONFIGS)
    if env:
        e.update(env)
    p = subprocess.run([BIN, *map(str, args)], input=input, capture_output=True,
                       text=isinstance(input, str) or input is None, env=e, timeout=timeout, cwd=cwd)
    if check is not None and p.returncode != check:
        raise AssertionError(f"grasp-ml {' '.join(map(str, args))}: exit {p.returncode}, expected {check}\n"
                             f"stdout: {p.stdout[:3000]}\nstderr: {p.stderr[:3000]}")
    return p


class CliTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="graspml-cli-")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def path(self, name):
        return os.path.join(self.tmp, name)

    def write(self, name, text):
        p = self.path(name)
        with open(p, "w") as f:
            f.write(text)
        return p

    def assertFails(self, args, code, pattern, input=None):
        """The command exits with `code` and stderr matches `pattern` (regex)."""
        p = run(*args, input=input)
        self.assertEqual(p.returncode, code, f"stdout: {p.stdout}\nstderr: {p.stderr}")
        self.assertRegex(p.stderr, pattern)
        return p

    def assertNoLeftovers(self, name=None):
        """No output file `name` and no temporary files in the test folder."""
        left = os.listdir(self.tmp)
        if name is not None:
            self.assertNotIn(name, left)
        self.assertFalse([f for f in left if ".tmp" in f], f"temporary files left: {left}")

    def info_json(self, path):
        return json.loads(run("info", path, "--json", check=0).stdout)
