"""Run one scenario through the same driver as `make hil run` (shared by the HIL tests)."""
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
RUN = [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py")]
ENV = dict(os.environ, CB_FREE_PORT="1")


def run_hil(tmp_path, name, *extra, timeout=300, env=None):
    d = tmp_path / os.path.basename(name).removesuffix(".json")
    p = subprocess.run(RUN + ["--scenario", name, "--short", "--run-dir", str(d), "--quiet",
                              *extra], capture_output=True, text=True, timeout=timeout,
                       env=dict(ENV, **(env or {})))
    return p, d


def truth_array(d):
    """truth.bin of run folder d as one writable (rows, cols) array and {column: slice}, for
    tests that doctor a run (write back with a.tofile(d / "truth.bin"))."""
    meta = json.loads((d / "truth.json").read_text())
    a = np.fromfile(d / "truth.bin").reshape(-1, meta["n_cols"])
    cols, i = {}, 0
    for name, k in meta["columns"]:
        cols[name] = slice(i, i + k)
        i += k
    return a, cols
