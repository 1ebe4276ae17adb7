"""Run one scenario through the same driver as `make hil run` (shared by the HIL tests)."""
import os
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
RUN = [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py")]
ENV = dict(os.environ, CB_FREE_PORT="1")


def run_hil(tmp_path, name, *extra, timeout=300):
    d = tmp_path / os.path.basename(name).removesuffix(".json")
    p = subprocess.run(RUN + ["--scenario", name, "--short", "--run-dir", str(d), "--quiet",
                              *extra], capture_output=True, text=True, timeout=timeout, env=ENV)
    return p, d
