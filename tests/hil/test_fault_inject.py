"""Fault layer, end to end (docs/faults.md "Injection"): two short push_back-like runs with
scripted faults (tests/hil/scenarios/fault_inject_*.json). Checks that the faults were really
injected at the scripted times, from the run's own records: the CAN traces (python-can, and
the error frames from the candump lines), the truth record (true vs sensed values, supply
pressure) and the processes' injection counts. Not the robot's response (others test that)."""
import json
import math
import os
import re

import numpy as np
import pytest

from hilrun import run_hil

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCEN = os.path.join(ROOT, "tests", "hil", "scenarios")

from cbtools.can import cbtrace
from cbtools.can import cb_can_layout as L


def _truth(d):
    meta = json.load(open(os.path.join(d, "truth.json")))
    a = np.fromfile(os.path.join(d, "truth.bin")).reshape(-1, meta["n_cols"])
    cols, i = {}, 0
    for name, n in meta["columns"]:
        cols[name] = a[:, i:i + n] if n > 1 else a[:, i]
        i += n
    return cols


def _counts(d, prog):
    text = open(os.path.join(d, prog + ".log")).read()
    m = re.search(prog + r": can_faults (\{.*\})", text)
    assert m, f"{prog}.log has no can_faults line"
    return json.loads(m.group(1))


@pytest.fixture(scope="module")
def can_run(tmp_path_factory):
    p, d = run_hil(tmp_path_factory.mktemp("fi"), os.path.join(SCEN, "fault_inject_can_sensor.json"),
                   "--lean", "--traces")
    assert p.returncode in (0, 1), p.stderr[-2000:]  # ran to the end (verdict not asserted)
    return d


@pytest.fixture(scope="module")
def hyd_run(tmp_path_factory):
    p, d = run_hil(tmp_path_factory.mktemp("fh"), os.path.join(SCEN, "fault_inject_hyd_imu.json"),
                   "--lean")
    assert p.returncode in (0, 1), p.stderr[-2000:]
    return d


def _frames(d, bus):
    return [m for m in cbtrace.read_log(os.path.join(d, bus + ".log")) if not m.is_error_frame
            and not m.is_extended_id]


def test_can_loss_at_the_scripted_rate_and_time(can_run):
    msgs = _frames(can_run, "r_leg")
    n_ids = 1 + len(L.BUS_JOINTS[0])  # one command + 7 states per WBC period
    t = np.array([m.timestamp for m in msgs])
    # before the fault: every frame of every period is there (the reference count)
    before = np.sum(t < 1.0 - 1e-9)
    assert before == n_ids * 1000
    # in [1.0, 2.5) s: 10 % lost, binomial bounds (4.5 sd)
    n = n_ids * 1500
    seen = np.sum((t >= 1.0 - 1e-9) & (t < 2.5 - 1e-9))
    lost = n - seen
    sd = math.sqrt(n * 0.1 * 0.9)
    assert abs(lost - 0.1 * n) <= 4.5 * sd, (lost, n)
    # the processes counted exactly the frames missing from the trace
    c = _counts(can_run, "cb_joint_fw").get("can_loss", 0) + \
        _counts(can_run, "cb_wbc_fw").get("can_loss", 0)
    assert c == lost
    # another bus, same period: nothing lost
    t2 = np.array([m.timestamp for m in _frames(can_run, "l_leg")])
    assert np.sum((t2 >= 1.0 - 1e-9) & (t2 < 2.5 - 1e-9)) == n


def test_crc_errors_and_bus_off_show_as_error_frames(can_run):
    # torso_neck: 5 % of the frames in [1.0, 1.5) s hit a CRC error: gone, an error frame each
    errs = cbtrace.read_error_frames(os.path.join(can_run, "torso_neck.log"))
    assert errs and all(e["classes"] == ["prot", "buserror", "cnt"] and e["data"][3] == 0x08
                        for e in errs)
    assert all(1.0 - 1e-9 <= e["t"] < 1.5 for e in errs)
    n = (1 + len(L.BUS_JOINTS[2])) * 500
    assert abs(len(errs) - 0.05 * n) <= 4.5 * math.sqrt(n * 0.05 * 0.95)
    # python-can reads them as error frames too
    pc = [m for m in cbtrace.read_log(os.path.join(can_run, "torso_neck.log")) if m.is_error_frame]
    assert len(pc) == len(errs)
    t = np.array([m.timestamp for m in _frames(can_run, "torso_neck")])
    assert np.sum((t >= 1.0 - 1e-9) & (t < 1.5 - 1e-9)) == n - len(errs)
    # l_arm: bus off from 1.5 s for 0.1 s + 10 ms recovery: no frame, one report per node
    ev = [(round(e["t"], 6), e["classes"])
          for e in cbtrace.read_error_frames(os.path.join(can_run, "l_arm.log"))]
    assert ev == [(1.5, ["busoff"])] * 2 + [(1.61, ["restarted"])] * 2
    t = np.array([m.timestamp for m in _frames(can_run, "l_arm")])
    assert not np.any((t >= 1.5 - 1e-9) & (t < 1.61 - 1e-9))
    assert np.sum((t >= 1.61 - 1e-9) & (t < 1.71 - 1e-9)) == (1 + len(L.BUS_JOINTS[4])) * 100


def test_loadcell_offset_on_the_wire_only(can_run):
    c = _truth(can_run)
    j = L.joint_names().index("R_KNEE")
    t_wire = c["t_s"] - 2e-4  # the wiring sample of each row's step
    d = c["wire_rod_force_N"] - c["sensor_rod_force_N"]
    on = (t_wire >= 1.0 - 1e-9) & (t_wire < 2.0 - 1e-9)
    assert np.allclose(d[on, j], 200.0, atol=1e-9) and on.sum() > 100
    assert np.all(d[~on, j] == 0.0)
    assert np.all(np.delete(d, j, axis=1) == 0.0)  # no other joint touched
    # the encoders are untouched; the wire sample is the quantised true angle
    assert np.allclose(c["wire_q_rad"], c["sensor_q_rad"], rtol=0, atol=1e-12)


def test_supply_drop_gyro_bias_and_stuck_encoder(hyd_run):
    c = _truth(hyd_run)
    t = c["t_s"]
    # truth: the supply in effect during each row's step (0.2 ms before t_s)
    tk = t - 2e-4
    want = np.where(tk < 1.0 - 1e-9, 21e6,
                    np.where(tk < 1.2 - 1e-9, 21e6 + (15e6 - 21e6) * (tk - 1.0) / 0.2, 15e6))
    assert np.allclose(c["supply_Pa"], want, rtol=0, atol=1.0)
    # the gyro bias: +3 deg/s on y only, from 1.2 s for 0.5 s
    d = c["wire_gyro_b"] - c["sensor_gyro_b"]
    on = (tk >= 1.2 - 1e-9) & (tk < 1.7 - 1e-9)
    assert np.allclose(d[on, 1], math.radians(3.0), atol=1e-12)
    assert np.all(d[~on] == 0.0) and np.all(d[:, [0, 2]] == 0.0)
    # the stuck encoder: the wire angle constant over its window, while the true one moves
    j = L.joint_names().index("L_KNEE")
    st = (tk >= 1.2 - 1e-9) & (tk < 1.5 - 1e-9)
    assert np.ptp(c["wire_q_rad"][st, j]) == 0.0
    assert np.ptp(c["q_rad"][st, j]) > 1e-6
    assert np.all(c["wire_q_rad"][~st, j] == c["sensor_q_rad"][~st, j])
