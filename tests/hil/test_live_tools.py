"""push.py / cmd.py refuse bad input with a readable message before sending anything, and
say so clearly when no run is listening (no HIL run needed)."""
import math
import os
import subprocess
import sys

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.hil import push

NO_HUB = "tcpq://127.0.0.1:9"  # nothing listens on the discard port


def run(tool, *args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "tools", "hil", tool), *args,
                           "--url", NO_HUB], capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize("args,msg", [
    (["--at", "elbow"], "not a link of CB"),
    (["--dir", "sideways"], "--dir 'sideways'"),
    (["--dir", "0,0,0"], "zero"),
    (["--impulse", "-3"], "must be > 0"),
    (["--impulse", "nan"], "must be > 0"),
    (["--impulse", "500"], "<= 200"),
    (["--impulse", "100", "--duration", "0.02"], "peak force"),
    (["--impulse", "5", "--force", "50"], "exactly one"),
    (["--duration", "5"], "0.01 .. 2 s"),
    (["--profile", "square"], "half_sine or step"),
    (["--point", "0,0"], "three finite numbers"),
])
def test_push_bad_values_are_refused_before_sending(args, msg):
    p = run("push.py", *args)
    assert p.returncode == 2 and msg in p.stderr, p.stderr
    assert "no LCM hub" not in p.stderr  # refused before any connection attempt


def test_push_plan_impulse_to_peak():
    a = push.parse_args(["--at", "torso", "--dir", "left", "--impulse", "20", "--duration", "0.2"])
    p = push.plan(a)
    assert p["link_name"] == "chest" and p["link"] == push.link_names().index("chest")
    assert math.isclose(p["peak"], 20 * math.pi / 0.4)  # half-sine: I = 2 F T / pi
    assert math.isclose(p["force"][1], p["peak"]) and p["force"][0] == 0.0
    b = push.plan(push.parse_args(["--impulse", "20", "--duration", "0.2", "--profile", "step"]))
    assert math.isclose(b["peak"], 100.0) and b["force"][0] < 0  # back = -x


def test_push_link_index_is_the_firmware_order():
    n = push.link_names()
    h = open(os.path.join(ROOT, "build", "gen", "cb_model.h")).read()
    for i, name in enumerate(n):
        assert f"#define CB_L_{name.upper()} {i}\n" in h, name


def test_tools_say_when_no_run_is_listening():
    p = run("push.py", "--impulse", "20")
    assert p.returncode == 2 and ("no LCM hub" in p.stderr or "cannot connect" in p.stderr), p.stderr
    q = run("cmd.py", "mode", "BALANCE")
    assert q.returncode == 2 and ("no LCM hub" in q.stderr or "cannot connect" in q.stderr)


@pytest.mark.parametrize("args,msg", [
    (["mode", "DANCE"], "mode: one of"),
    (["com", "0.1", "0"], "three numbers"),
    (["com", "0.9", "0", "0.8"], "|x|, |y|"),
    (["com", "0", "0", "1.5"], "z must be within"),
    (["com", "0", "inf", "0.8"], "must be finite"),
    (["gains", "400", "300", "5000"], "four numbers"),
    (["gains", "400", "300", "50000", "500"], "KP_Z"),
    (["gains", "400", "x", "5000", "500"], "not a number"),
    (["jump"], "unknown command"),
])
def test_cmd_bad_values_are_refused_before_sending(args, msg):
    p = run("cmd.py", *args)
    assert p.returncode == 2 and msg in p.stderr, p.stderr
