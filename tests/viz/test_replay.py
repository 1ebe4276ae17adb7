"""The 3-D replay every HIL run writes (runs/<ts>/replay.html) loads in a real browser:
Debian's headless chromium with software WebGL (swiftshader) opens it offline, the page
reports its scene loaded and logs no error, and the robot is really drawn: the robot region
of the screenshot differs from the same page with the robot hidden (#norobot)."""
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
RUN = [sys.executable, os.path.join(ROOT, "tools", "hil", "run.py")]
ENV = dict(os.environ, CB_FREE_PORT="1")
SHOT_DIR = os.path.join(ROOT, "build", "test-viz")
CHROMIUM = shutil.which("chromium")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("viz") / "push_back"
    p = subprocess.run(RUN + ["--scenario", "push_back", "--short", "--run-dir", str(d),
                              "--quiet", "--no-plots"], capture_output=True, text=True,
                       timeout=300, env=ENV)
    assert p.returncode == 0, p.stdout + p.stderr
    return d


def render(html, out_png, fragment=""):
    """Screenshot of html (file://...#fragment); returns chromium's stderr (console lines)."""
    p = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--enable-unsafe-swiftshader",
                        "--use-angle=swiftshader", "--window-size=1000,700",
                        "--virtual-time-budget=5000", "--enable-logging=stderr", "--v=0",
                        f"--screenshot={out_png}", f"file://{html}{fragment}"],
                       capture_output=True, text=True, timeout=120)
    assert os.path.exists(out_png), p.stderr[-2000:]
    return p.stderr


def console(stderr):
    return [ln for ln in stderr.splitlines() if ":CONSOLE" in ln]


def test_every_run_writes_a_self_contained_replay(run_dir):
    html = (run_dir / "replay.html").read_text()
    size = len(html.encode())
    assert 0.9e6 < size < 4e6, size  # viewer inlined (~0.85 MB) + 6 s at 40 Hz
    # offline: no script, stylesheet or fetch from the network
    assert not re.search(r"""(src|href)\s*=\s*["']https?:""", html)
    meta = json.loads(re.search(r"const META = (\{.*?\}), CMDS", html).group(1))
    assert meta["n_frames"] >= 6 * 30  # 6 s at >= 30 frames/s
    assert len(meta["joints"]) == 35    # base + 34 joints: every link


def test_replay_renders_robot_without_console_errors(run_dir):
    if CHROMIUM is None:  # `make pytest` installs it first (Makefile PYTEST_SETS): never a skip
        pytest.fail("missing dependency: chromium (tools/setup.sh CB_SETUP_EXTRA=viz)")
    from PIL import Image
    os.makedirs(SHOT_DIR, exist_ok=True)
    html = str(run_dir / "replay.html")
    shot, bare = os.path.join(SHOT_DIR, "replay.png"), os.path.join(SHOT_DIR, "replay_bare.png")
    err = render(html, shot, "#t=2.15")  # during the first push (2.0-2.3 s)
    lines = console(err)
    assert any("CB_REPLAY_OK frames=" in ln for ln in lines), err[-3000:]
    bad = [ln for ln in lines if "ERROR" in ln or "Uncaught" in ln or "CB_REPLAY_ERROR" in ln
           or "WebGL" in ln]
    assert not bad, bad
    render(html, bare, "#t=2.15&norobot")
    a = np.asarray(Image.open(shot).convert("RGB"), float)
    b = np.asarray(Image.open(bare).convert("RGB"), float)
    h, w, _ = a.shape
    # robot region: the middle of the view (the camera looks at the pelvis)
    ra, rb = a[h // 8: 7 * h // 8, w // 3: 2 * w // 3], b[h // 8: 7 * h // 8, w // 3: 2 * w // 3]
    changed = (np.abs(ra - rb).sum(axis=2) > 30).mean()
    assert changed > 0.05, f"robot covers only {changed:.1%} of its region"
    assert ra.std() > 10, "robot region is blank"
    # and the robot is only there: the corners of the view are the same with and without it
    corner = np.abs(a[: h // 10, -w // 10:] - b[: h // 10, -w // 10:]).sum(axis=2)
    assert (corner > 30).mean() < 0.01
