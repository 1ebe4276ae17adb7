"""Processor in the loop (docs/mcu.md "Processor in the loop"): the bare-metal Cortex-M7 WBC
board image in QEMU closes the loop with the HIL (`run.py --pil m7`), graded on the
emulator's truth.

One short closed-loop case, the dead leg board of tests/hil/test_faults.py (r_knee dead at
1.2 s, 2 s simulated: tests/hil/scenarios/pil_leg_dead.json): with the image as the WBC the robot must balance, detect and react as
the host image does. The bridge itself is checked by the same image built for the host
(`--pil host`): its closed loop must give the host cb_wbc_fw run's truth bit for bit, so what
differs with the M7 image is the M7's arithmetic and nothing in the channel.
"""
import json
import os
import shutil

import numpy as np
import pytest

from hilrun import ROOT, run_hil

SCEN = os.path.join(ROOT, "tests", "hil", "scenarios")
LEAN = ("--isolated", "--lean")
ELF = os.path.join(ROOT, "build", "mcu", "cb_wbc_pil_m7.elf")
T_FAULT = 1.2


def _run(tmp_path, *extra):
    p, d = run_hil(tmp_path, os.path.join(SCEN, "pil_leg_dead.json"), *LEAN, *extra)
    assert p.returncode in (0, 1), p.stdout + p.stderr  # not 3: no part failed the run
    return p, d, json.loads((d / "summary.json").read_text())


@pytest.fixture(scope="module")
def m7(tmp_path_factory):
    if shutil.which("qemu-system-arm") is None or not os.path.exists(ELF):
        pytest.fail(f"missing: qemu-system-arm or {ELF} (make pytest builds it; "
                    "tools/setup.sh CB_SETUP_EXTRA=mcu installs QEMU)")
    return _run(tmp_path_factory.mktemp("m7"), "--pil", "m7")


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("host"))


def _faults(d):
    return [json.loads(ln) for ln in (d / "faults_wbc.jsonl").read_text().splitlines()]


def _truth(d):
    from cbtools.hil import metrics
    return metrics.Truth(str(d))


def test_m7_image_balances_with_a_dead_leg_board(m7, host):
    p, d, s = m7
    tr = _truth(d)
    t = tr["t_s"]
    assert t[-1] > 1.99, "the run did not last its 2 s"
    assert tr["fallen"].max() == 0
    m = t >= T_FAULT + 0.002
    i0 = np.searchsorted(t, T_FAULT)
    assert np.abs(tr["com_w"][m] - tr["com_w"][i0]).max() < 0.02
    assert np.abs(tr["com_vel_w"][m]).max() < 0.1
    j = __import__("cbtools.hil.metrics", fromlist=["joint_index"]).joint_index("r_knee")
    assert np.all(tr["valve_current_A"][m, j] == 0.0)  # the dead board's cylinder locked
    # the same detection and reaction as the host image: r_knee silent, no DESCENT
    det = [e for e in _faults(d) if e["kind"] == "board_silent"]
    host_det = [e for e in _faults(host[1]) if e["kind"] == "board_silent"]
    assert [(e["target"], e["reaction"]) for e in det] == [("r_knee", "none")], det
    assert det[0]["latency_ms"] <= 3.0
    assert [(e["t_s"], e["latency_ms"], e["mode"]) for e in det] == \
        [(e["t_s"], e["latency_ms"], e["mode"]) for e in host_det]
    assert not [e for e in _faults(d) if e["reaction"] == "descent"]
    # the controller's torques: the host's within 1e-9 of the largest (libm's last ulps, as in
    # the golden runs of make test-mcu), and the verdict the same
    from cbtools.hil import pil_compare
    r = pil_compare.compare(str(host[1]), str(d))
    worst = max(v for _, v in r["tau_absdiff_max_Nm_per_s"])
    assert worst < 1e-9 * 100.0, r["tau_absdiff_max_Nm_per_s"]  # torques are O(100 N m)
    assert r["pil_verdict"]["pass"] == r["host_verdict"]["pass"]


def test_m7_image_cost_in_the_loop(m7):
    p, d, s = m7
    pil = s["pil"]
    assert pil["ticks"] == 2000, pil
    assert pil["overruns"] == 0 and pil["faults_lost"] == 0, pil
    # instructions per tick (QEMU -icount shift=0): > 0, and within the 1 ms deadline of a
    # 400 MHz M7 at IPC 1 (docs/mcu.md)
    ins = pil["insn_per_tick"]
    assert 10000 < ins["p50"] <= ins["p99"] <= ins["max"] + ins["bin"], ins
    assert ins["max"] < 400000, ins
    assert pil["margin_to_1ms"] > 0
    assert pil["echo_n"] == 200 and pil["tick_wall_us"]["p50"] > 0


def test_bridge_is_exact_with_the_host_built_image(tmp_path, host):
    """The PIL board + bridge around the host-built image reproduce cb_wbc_fw bit for bit."""
    p, d, s = _run(tmp_path, "--pil", "host")
    a = (host[1] / "truth.bin").read_bytes()
    b = (d / "truth.bin").read_bytes()
    assert len(a) == len(b) and a == b, "truth differs between cb_wbc_fw and the bridged image"
    from cbtools.hil import pil_compare
    r = pil_compare.compare(str(host[1]), str(d))  # the controller's torques, tick by tick
    assert r["wbc_ticks"] == 2000 and r["first_tau_diff"] is None, r["first_tau_diff"]
    assert _faults(d) == _faults(host[1])


def test_m4f_joint_image_in_the_loop_is_bitwise(tmp_path, host):
    """l_knee (the knee that carries the robot once r_knee is dead) as the M4F joint image in
    QEMU, the other 33 boards in cb_joint_fw: float32 without transcendental functions, so
    the truth (its torque tracking included) equals the host run's bit for bit."""
    elf = os.path.join(ROOT, "build", "mcu", "cb_joint_pil_m4f.elf")
    if not os.path.exists(elf):
        pytest.fail(f"{elf} not built (make pytest builds it)")
    p, d, s = _run(tmp_path, "--pil", "m4f", "--pil-board", "l_knee")
    pil = s["pil"]
    assert pil["board"] == "l_knee" and pil["ticks"] == 10000 and pil["overruns"] == 0, pil
    assert 0 < pil["insn_per_tick"]["max"] < 34000, pil  # 200 us at 170 MHz, IPC 1
    assert (d / "truth.bin").read_bytes() == (host[1] / "truth.bin").read_bytes()
    assert _faults(d) == _faults(host[1])


def test_missing_image_fails_naming_the_part(tmp_path):
    p, d = run_hil(tmp_path, os.path.join(SCEN, "pil_leg_dead.json"), *LEAN, "--pil", "m7",
                   env={"CB_PIL_ELF": str(tmp_path / "nothing.elf")})
    assert p.returncode == 3, p.stdout + p.stderr
    assert "wbc image" in p.stderr and "missing" in p.stderr, p.stderr


def test_silent_image_times_out_and_leaves_no_qemu(tmp_path):
    """An image that never opens the channel (the QEMU-board WBC image): the bridge gives up
    after CB_PIL_TIMEOUT_S naming the image, and the supervisor leaves no QEMU behind."""
    other = os.path.join(ROOT, "build", "mcu", "cb_wbc_board_m7.elf")
    if not os.path.exists(other):
        pytest.fail(f"{other} not built (make mcu)")
    p, d = run_hil(tmp_path, os.path.join(SCEN, "pil_leg_dead.json"), *LEAN, "--pil", "m7",
                   env={"CB_PIL_ELF": other, "CB_PIL_TIMEOUT_S": "3"})
    assert p.returncode == 3, p.stdout + p.stderr
    log = (d / "cb_wbc_fw.log").read_text()
    # the bridge's time-out, or the supervisor noticing the image's exit first: either names it
    assert "the WBC image (QEMU) did not" in log or "wbc image" in p.stderr, p.stderr + log
    left = [ln for ln in os.popen("ps -eo args").read().splitlines()
            if "qemu-system-arm" in ln and str(d) in ln]
    assert not left, left
