"""End-to-end HIL: the unmodified firmware images (cb_joint_fw, cb_wbc_fw) against the
emulator (cbsim) over the lockstep wiring, CAN (vbus backend) and LCM, through the same driver
as `make hil run`. Short scenario versions keep this inside make test."""
import json
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from hilrun import ENV, RUN, run_hil


def leftover(tag):
    out = subprocess.run(["pgrep", "-f", tag], capture_output=True, text=True).stdout.split()
    return [pid for pid in out if int(pid) != os.getpid()]


def test_push_back_short_passes(push_back_run):
    p, d = push_back_run
    assert p.returncode == 0, p.stdout + p.stderr
    summary = json.loads((d / "summary.json").read_text())
    assert summary["pass"] is True
    assert summary["checks"]["no_fall"] and summary["checks"]["cop_leads_com"]
    assert summary["metrics"]["wbc_cycles"] == 6000  # 1 kHz over 6 s, recorded in lockstep
    # LCM is best effort off the control path: every CB_WBC message is on the log or counted
    # as dropped by the wait-free queue (drops happen when the machine is loaded)
    wbc_log = (d / "cb_wbc_fw.log").read_text()
    dropped = int(re.search(r"LCM pushed \d+ dropped (\d+)", wbc_log).group(1))
    assert summary["lcm_wbc_messages"] >= 6000 - dropped
    assert summary["lcm_wbc_messages"] >= 5000
    assert (d / "fig10.png").stat().st_size > 10000
    # the firmware really ran: accepted commands, hydraulic valves active, no bad frames
    wbc_log = (d / "cb_wbc_fw.log").read_text()
    assert "GCOMP -> BALANCE" in wbc_log and "0 CAN frames rejected" in wbc_log
    truth = np.fromfile(d / "truth.bin").reshape(-1, json.loads((d / "truth.json").read_text())["n_cols"])
    assert truth.shape[0] > 1000


SCENARIOS = ["gcomp_hung", "side_push_liftoff", "push_knee",
             "squat_torso", "arm_shake", "uneven_ground", "uneven_slope"]
# push_torso, push_hip, leg_reach and the other scenarios of issue 22: tests/hil/test_paper.py


@pytest.mark.parametrize("name", SCENARIOS)
def test_scenario_short_passes(tmp_path, name):
    p, d = run_hil(tmp_path, name, "--no-plots")
    assert p.returncode == 0, p.stdout + p.stderr
    summary = json.loads((d / "summary.json").read_text())
    assert summary["pass"] is True and summary["checks"], summary


def test_two_runs_are_identical(tmp_path):
    a, da = run_hil(tmp_path / "a", "push_back")
    b, db = run_hil(tmp_path / "b", "push_back")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    assert (da / "truth.bin").read_bytes() == (db / "truth.bin").read_bytes()
    ma = json.loads((da / "summary.json").read_text())
    mb = json.loads((db / "summary.json").read_text())
    assert ma["metrics"] == mb["metrics"] and ma["checks"] == mb["checks"]
    for bus in ("r_leg", "l_leg", "torso_neck", "r_arm", "l_arm"):  # CAN traces, sim time
        assert (da / f"{bus}.log").read_bytes() == (db / f"{bus}.log").read_bytes(), bus


def _start_driver(tmp_path):
    d = tmp_path / "r"
    proc = subprocess.Popen(RUN + ["--scenario", "push_back", "--run-dir", str(d)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    tag = f"/cb_hil_{proc.pid}"
    t0 = time.time()
    while time.time() - t0 < 60:  # wait until the emulator is stepping
        if (d / "truth.bin").exists() and (d / "truth.bin").stat().st_size > 100000:
            break
        time.sleep(0.2)
    return proc, tag


def test_dead_firmware_is_named_and_everything_stops(tmp_path):
    proc, tag = _start_driver(tmp_path)
    subprocess.run(["pkill", "-KILL", "-f", f"cb_joint_fw --shm {tag}"])
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 3, out + err
    assert "joint firmware" in err
    time.sleep(0.5)
    assert leftover(tag) == []


def test_ctrl_c_leaves_no_orphans(tmp_path):
    proc, tag = _start_driver(tmp_path)
    assert len(leftover(tag)) >= 3  # emulator + two firmware images
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, out + err
    time.sleep(0.5)
    assert leftover(tag) == []


def test_bad_scenario_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "bad", "paper": "-", "description": "-",
                               "duration_s": 1, "short_duration_s": 1, "mount": "sideways",
                               "commands": [], "pass": {}}))
    p = subprocess.run(RUN + ["--scenario", str(bad)], capture_output=True, text=True, env=ENV)
    assert p.returncode == 2
    assert "mount must be 'ground' or 'hung'" in p.stderr


def test_paper_horizontal_gains_fall(tmp_path):
    """Issue 10 item 5 (docs/results.md, 'Paper gains'): §III-D's horizontal (100, 50) under
    push_back's 23 N s push. The truth verdict must be a fall; if a change makes it survive,
    the finding in the docs is out of date."""
    scen = os.path.join(os.path.dirname(__file__), "scenarios", "push_back_paper_gains.json")
    p, d = run_hil(tmp_path, scen, "--no-plots")
    assert p.returncode == 1, p.stdout + p.stderr
    s = json.loads((d / "summary.json").read_text())
    assert s["checks"]["no_fall"] is False
    assert "fall detector fired" in s["reasons"]["no_fall"]
    assert s["reported"]["cop_des_max_abs_x_m"] <= 0.135 + 1e-9  # desired CoP clamped, as always
