"""Issue 11, compute faults and the firmware's responses, end to end through the same driver as
`make hil run` (docs/faults.md "Detection and responses"). Each run is short (2.5-3.5 s) and
every verdict is judged on the emulator's truth (truth.bin: valve currents, applied joint
torques, joint velocities, CoM, the fall detector); the detections come from summary.json's
`faults` block and, for one run, from CB_FAULT on the LCM log decoded by python-lcm."""
import json
import os
import re

import numpy as np
import pytest

from hilrun import run_hil

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCEN = os.path.join(os.path.dirname(__file__), "scenarios")

T_FAULT = 1.5  # every fault scenario here starts its fault at 1.5 s
LEAN = ("--isolated", "--lean")


def truth(d):
    meta = json.loads((d / "truth.json").read_text())
    raw = np.fromfile(d / "truth.bin").reshape(-1, meta["n_cols"])
    cols, k = {}, 0
    for name, n in meta["columns"]:
        cols[name] = raw[:, k:k + n]
        k += n
    cols["t"] = cols["t_s"][:, 0]
    return cols


def joint(name):
    from cbtools.hil import metrics
    return metrics.joint_index(name)


def run(tmp_path, name, *extra, env=None):
    p, d = run_hil(tmp_path, os.path.join(SCEN, name + ".json"), *extra, env=env)
    assert p.returncode in (0, 1), p.stdout + p.stderr  # not 3: no part failed the run
    s = json.loads((d / "summary.json").read_text())
    return p, d, s


def detections(s, kind, target=None):
    return [e for e in s["faults"]["detected"]
            if e["kind"] == kind and (target is None or e["target"] == target)]


def damping_fraction(tr, t_a, t_b, dq_min=0.05):
    """Share of the moving joint samples in [t_a, t_b) whose applied torque opposes the joint
    velocity (tau * dq < 0), and how many moving samples there were."""
    m = (tr["t"] >= t_a) & (tr["t"] < t_b)
    moving = np.abs(tr["dq_rad_s"][m]) > dq_min
    opposing = (tr["tau_Nm"][m] * tr["dq_rad_s"][m] < 0) & moving
    return opposing.sum() / max(1, moving.sum()), int(moving.sum())


@pytest.fixture(scope="module")
def arm_dead(tmp_path_factory):
    # with the LCM hub and logger: CB_FAULT is checked on the log
    return run(tmp_path_factory.mktemp("arm"), "fault_arm_dead", "--isolated", "--no-plots")


def test_arm_board_dead_robot_keeps_balancing(arm_dead):
    p, d, s = arm_dead
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    tr = truth(d)
    after = tr["t"] >= T_FAULT
    assert tr["fallen"][:, 0].max() == 0
    # the truth CoM stays over the feet: within 2 cm horizontally of where it was at the fault
    i0 = np.searchsorted(tr["t"], T_FAULT)
    dxy = np.hypot(*(tr["com_w"][after, :2] - tr["com_w"][i0, :2]).T)
    assert dxy.max() < 0.02, dxy.max()
    assert abs(tr["com_w"][after, 2] - tr["com_w"][i0, 2]).max() < 0.02
    # the dead board's valve is at 0 A from the fault on, the others keep working
    j = joint("r_elbow")
    assert np.all(tr["valve_current_A"][tr["t"] >= T_FAULT + 0.001, j] == 0.0)
    others = np.delete(tr["valve_current_A"][after], j, axis=1)
    assert np.all(np.count_nonzero(others, axis=1) == others.shape[1])
    # detected by the WBC as a silent board within 3 ms of the fault, joint made inactive
    det = detections(s, "board_silent", "r_elbow")
    assert len(det) == 1 and det[0]["injected"] == 0, s["faults"]
    assert det[0]["source"] == "wbc" and det[0]["reaction"] == "joint_inactive"
    assert 0.0 < det[0]["latency_ms"] <= 3.0
    assert s["faults"]["injected"] == [{"kind": "board_dead", "t_s": 1.5, "dur_s": 0.0,
                                        "target": "r_elbow", "params": {}}]
    assert s["faults"]["records_lost"] == 0  # a normal stop loses no record
    assert s["faults"]["nan_blocked"] == {"valve": 0, "can": 0}
    assert not detections(s, "board_silent", "r_knee")  # no other board was lost


def test_silent_board_latency_on_cb_fault(arm_dead):
    """The same detection as published on CB_FAULT, read back from the run's LCM log."""
    from cbtools.lcm import cblog
    p, d, s = arm_dead
    log = cblog.load(str(d / "lcm.log"), channels=["CB_FAULT"])
    f = log["CB_FAULT"]
    names = list(f["target_name_str"])
    from cbtools.lcm import lcmtypes as cblcm
    k = [i for i, n in enumerate(names) if n == "r_elbow"
         and f["kind"][i] == cblcm.fault.KIND_BOARD_SILENT]
    assert len(k) == 1, names
    i = k[0]
    assert f["source"][i] == cblcm.fault.SOURCE_WBC
    assert f["reaction"][i] == cblcm.fault.REACTION_JOINT_INACTIVE
    assert f["mode"][i] == 4  # still BALANCE
    # the detector's own latency: from the first missing state frame (<= 3 ms)
    assert 0 <= f["latency_us"][i] <= 3000
    t_det = f.t_us[i] * 1e-6
    assert 0.0 < t_det - T_FAULT <= 0.003
    assert abs(t_det - detections(s, "board_silent", "r_elbow")[0]["t_s"]) < 1e-9


def test_leg_board_dead_locked_joint_robot_keeps_balancing(tmp_path):
    """Issue 21, the loss rule by role: a single dead leg board leaves its cylinder locked
    (valve at 0 A); the WBC keeps it as a rigid joint and balances on the others -- no
    DESCENT, judged on truth."""
    p, d, s = run(tmp_path, "fault_leg_dead", *LEAN)
    tr = truth(d)
    det = detections(s, "board_silent", "r_knee")
    assert [e["reaction"] for e in det] == ["none"], s["faults"]
    assert det[0]["latency_ms"] <= 3.0
    assert not [e for e in s["faults"]["detected"] if e["reaction"] == "descent"], s["faults"]
    t_det = det[0]["t_s"]
    # the WBC stays in BALANCE (command.MODE_BALANCE = 4)
    from cbtools.hil import rec_diff
    rec = rec_diff.read_rec(str(d))
    modes = rec["mode"][rec["t_us"] >= t_det * 1e6 + 1000]
    assert modes.size > 1000 and np.all(modes == 4)
    # truth: the dead board's valve at 0 A, every healthy board drives its valve
    j = joint("r_knee")
    m = tr["t"] >= t_det + 0.002
    assert np.all(tr["valve_current_A"][m, j] == 0.0)
    healthy = np.delete(tr["valve_current_A"][m], j, axis=1)
    assert np.all(np.count_nonzero(healthy, axis=1) == healthy.shape[1])
    # the robot is up and balanced: no fall, the CoM within 2 cm of where it was
    assert tr["fallen"][:, 0].max() == 0
    i0 = np.searchsorted(tr["t"], T_FAULT)
    assert np.abs(tr["com_w"][m] - tr["com_w"][i0]).max() < 0.02
    assert np.abs(tr["com_vel_w"][m]).max() < 0.1


def test_wbc_death_boards_damp_within_their_watchdog(tmp_path):
    """The boards' former fallback, safe damping (cb_joint_fw --cmd-loss damp), measured for
    docs/faults.md "Losing the WBC": a damped collapse. The default is now the hold (below)."""
    p, d, s = run(tmp_path, "fault_wbc_die", *LEAN, env={"CB_JOINT_CMD_LOSS": "damp"})
    assert "died (exit -9), as the scenario scripts" in p.stdout + p.stderr
    tr = truth(d)
    # the emulator ran to the end without the WBC
    assert tr["t"][-1] >= 3.0 - 0.002
    emu = detections(s, "peer_dead", "wbc firmware")
    assert len(emu) == 1 and emu[0]["source"] == "emulator" and emu[0]["injected"] == 0
    assert emu[0]["latency_ms"] == 0.0  # noticed in the very tick it died (simulated time)
    # every board keeps driving its valve (safe damping), none is switched off ...
    m = tr["t"] >= T_FAULT
    assert np.all(np.count_nonzero(tr["valve_current_A"][m], axis=1) == 34)
    # ... and from its 3 ms watchdog on, every moving joint's torque opposes its velocity:
    # actuator-space damping (with the WBC alive the same robot does not do this: below)
    frac, n = damping_fraction(tr, T_FAULT + 0.004, T_FAULT + 0.3)
    assert n > 100 and frac >= 0.98, (frac, n)
    # a damped collapse, not a free fall: the fall detector fires at least 2x later than a
    # free fall of the CoM to the ground would take
    i0 = np.searchsorted(tr["t"], T_FAULT)
    z0 = tr["com_w"][i0, 2]
    t_free = np.sqrt(2 * z0 / 9.81)
    fallen = tr["fallen"][:, 0] > 0
    t_fall = tr["t"][np.argmax(fallen)] if fallen.any() else np.inf
    assert t_fall - T_FAULT > 2 * t_free, (t_fall, t_free)
    # the WBC's record is cut at its death, and the loss is counted, not hidden
    assert s["faults"]["records_lost"] is not None and s["faults"]["records_lost"] >= 0
    assert int(s["metrics"]["wbc_cycles"]) + s["faults"]["records_lost"] == 1500


# ---- issue 21: the WBC dies, the boards hold on their own (JCTL_LOSS_HOLD, the default) ----
def _wbc_death_outcome(tr, t_die):
    """(fell, max |CoM velocity| after the death, CoM drop, horizontal CoM excursion), truth."""
    m = tr["t"] >= t_die
    i0 = np.searchsorted(tr["t"], t_die)
    fell = bool(tr["fallen"][:, 0].max() > 0)
    v = np.linalg.norm(tr["com_vel_w"][m], axis=1).max()
    drop = tr["com_w"][i0, 2] - tr["com_w"][m][:, 2].min()
    dxy = np.linalg.norm(tr["com_w"][m][:, :2] - tr["com_w"][i0, :2], axis=1).max()
    return fell, v, drop, dxy


def _wbc_death_run(tmp_path, name, t_die, t_end):
    p, d, s = run(tmp_path, name, *LEAN)
    assert "died (exit -9), as the scenario scripts" in p.stdout + p.stderr
    emu = detections(s, "peer_dead", "wbc firmware")
    assert len(emu) == 1 and abs(emu[0]["t_s"] - t_die) < 0.002
    tr = truth(d)
    assert tr["t"][-1] >= t_end - 0.002  # the emulator ran to the end without the WBC
    m = tr["t"] >= t_die + 0.004  # past the boards' 3 ms watchdog
    assert np.all(np.count_nonzero(tr["valve_current_A"][m], axis=1) == 34)  # every board acts
    return tr


def test_wbc_dies_standing_no_fall_for_10_s(tmp_path):
    """Issue 21 target: the WBC dies standing -> no fall for the 10 s after (was: fallen
    0.94 s after, CoM at 1.88 m/s, with the boards' safe damping)."""
    tr = _wbc_death_run(tmp_path, "fault_wbc_die_stand10", 1.5, 11.6)
    fell, v, drop, dxy = _wbc_death_outcome(tr, 1.5)
    assert not fell and tr["t"][-1] - 1.5 >= 10.0
    assert v < 0.1 and drop < 0.02 and dxy < 0.05, (v, drop, dxy)  # measured 0.02, 0.001, 0.033


def test_wbc_dies_then_10Ns_chest_push_no_fall(tmp_path):
    tr = _wbc_death_run(tmp_path, "fault_wbc_die_push", 1.5, 4.5)
    fell, v, drop, dxy = _wbc_death_outcome(tr, 1.5)
    assert not fell, (v, drop, dxy)
    assert v < 0.3 and drop < 0.03, (v, drop)  # measured 0.10 m/s, 3 mm
    # the push did reach the robot: the CoM moved with it (not a vacuous "no fall")
    i = np.searchsorted(tr["t"], [2.45, 2.9])
    assert np.linalg.norm(tr["com_vel_w"][i[0]:i[1]], axis=1).max() > 0.03


def test_wbc_dies_during_push_back_first_push(tmp_path):
    """Target: no fall, or a controlled descent with the CoM at <= 0.5 m/s."""
    tr = _wbc_death_run(tmp_path, "fault_wbc_die_in_push", 2.1, 5.0)
    fell, v, drop, dxy = _wbc_death_outcome(tr, 2.1)
    assert not fell and v <= 0.5, (v, drop, dxy)  # measured: no fall, 0.22 m/s


def test_wbc_restart_takes_the_robot_back(tmp_path):
    """Issue 21: the WBC dies at 1.5 s (the boards hold on their own, their 3 ms watchdog), a
    new one is started 1.0 s later (wbc_die restart_after_s) and takes the robot back from the
    hold without a torque step; push_back's 120 N chest push follows at 3.5 s. Judged on the
    truth. Without the restarted WBC's attitude from the feet its first torques stepped by up to
    118 N m and the CoM went 4.6 cm off before the push (docs/faults.md)."""
    p, d, s = run(tmp_path, "fault_wbc_restart", *LEAN)
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    assert "died (exit -9), as the scenario scripts" in p.stdout + p.stderr
    t_die, t_back = 1.5, 2.5
    assert s["wbc_restart"]["rejoined"]["t_s"] == t_back, s.get("wbc_restart")
    # (a) every board's own watchdog fires within 3 ms of the death, into its hold ...
    lost = detections(s, "cmd_timeout")
    assert len(lost) == 34 and {e["reaction"] for e in lost} == {"hold"}, lost
    assert all(e["injected"] == 0 and 0.0 < e["latency_ms"] <= 3.0 for e in lost), lost
    # ... and the restarted WBC clears every one of them within 20 ms of its start
    back = detections(s, "cmd_restored")
    assert len(back) == 34 and all(t_back < e["t_s"] <= t_back + 0.02 for e in back), back
    tr = truth(d)
    assert tr["fallen"][:, 0].max() == 0 and tr["t"][-1] >= 6.0 - 0.002
    # (b) no torque step at the takeover: the applied torques (truth) in the 0.2 s after the
    # restart stay within 20 N m of the hold's just before (measured 7.3 N m) and change from
    # one 1 ms row to the next by no more than in steady balance (1.7 vs 2.3 N m measured)
    t = tr["t"]
    tau = tr["tau_Nm"]
    ib = np.searchsorted(t, t_back - 0.001)
    m = (t >= t_back) & (t < t_back + 0.2)
    step = np.abs(tau[m] - tau[ib]).max()
    steady = np.abs(np.diff(tau[(t >= 1.0) & (t < t_die)], axis=0)).max()
    jump = np.abs(np.diff(tau[(t >= t_back - 0.001) & (t < t_back + 0.05)], axis=0)).max()
    assert step < 20.0 and jump < 1.5 * steady, (step, jump, steady)
    assert np.all(np.count_nonzero(tr["valve_current_A"][t >= t_back + 0.02], axis=1) == 34)
    # the CoM comes back onto its target under BALANCE: the centre between the feet (Σ_W's
    # origin, §IV-B; the truth's sole centres), before the push and again after it
    ctr = tr["sole_center_w"].reshape(len(t), 2, 3)[:, :, :2].mean(axis=1)
    off = np.linalg.norm(tr["com_w"][:, :2] - ctr, axis=1)
    assert off[(t >= t_back) & (t < 3.5)].max() < 0.02  # measured 0.67 cm (0.97 in the hold)
    assert off[(t >= 3.0) & (t < 3.5)].max() < 0.01  # measured 0.38 cm
    assert off[(t >= 3.5) & (t < 4.5)].max() > 0.03  # the push reached the robot (6.1 cm)
    assert off[t >= 5.8].max() < 0.01, off[t >= 5.8].max()  # within 1 cm from 5.63 s on
    # the restarted WBC balances (its own record, wbc.2.rec, after wbc.rec: records.py)
    from cbtools.hil import rec_diff
    rec = rec_diff.read_rec(str(d))
    after = rec["t_us"] >= (t_back + 0.01) * 1e6
    assert after.sum() > 2900 and np.all(rec["mode"][after] == 4)
    # nothing left behind: both WBC processes are gone, and the run's shared memory too
    for pid in s["wbc_restart"]["pids"]:
        assert not os.path.exists(f"/proc/{pid}"), pid
    ns = s["can_namespace"]
    assert not [f for f in os.listdir("/dev/shm")
                if ns in f or f == "cb_hil_" + ns.split("-")[0][1:]], ns


def test_ctrl_c_after_a_wbc_restart_leaves_nothing(tmp_path):
    """Ctrl-C once the restarted WBC runs: exit 130, neither WBC, nor the emulator or the boards
    left, nor the run's /dev/shm segments."""
    import signal
    import subprocess
    import time
    from hilrun import ENV, RUN
    d = tmp_path / "r"
    proc = subprocess.Popen(RUN + ["--scenario", os.path.join(SCEN, "fault_wbc_restart.json"),
                                   "--short", "--run-dir", str(d), "--quiet", *LEAN],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    tag = f"/cb_hil_{proc.pid}"
    log, t0 = d / "cb_wbc_fw_2.log", time.time()
    while time.time() - t0 < 120 and proc.poll() is None:  # until the new WBC has taken over
        if log.exists() and "base attitude from the feet" in log.read_text():
            break
        time.sleep(0.2)
    time.sleep(0.5)
    assert proc.poll() is None and "base attitude from the feet" in log.read_text()
    assert len(subprocess.run(["pgrep", "-f", tag], capture_output=True,
                              text=True).stdout.split()) >= 3  # emulator, boards, new WBC
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, out + err
    time.sleep(0.5)
    left = subprocess.run(["pgrep", "-f", tag], capture_output=True, text=True).stdout.split()
    assert left == [], left
    assert not [f for f in os.listdir("/dev/shm") if f == tag[1:] or f"r{proc.pid}-" in f]


def test_damping_criterion_fails_with_the_wbc_alive(push_back_run):
    """The criterion above is not vacuous: on the fault-free run, in the same window after the
    push, the balancing WBC's torques do not simply oppose the joint velocities."""
    p, d = push_back_run
    frac, n = damping_fraction(truth(d), 2.0, 2.3)
    assert n > 100 and frac < 0.9, (frac, n)


def test_wbc_overrun_detected_boards_recover(tmp_path):
    p, d, s = run(tmp_path, "fault_overrun", *LEAN)
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    ov = detections(s, "wbc_overrun")
    assert len(ov) == 1 and ov[0]["injected"] == 0
    assert abs(ov[0]["latency_ms"] - 5.0) < 1e-6  # the late tick ends 5 ticks after its start
    # the boards' watchdogs tripped (3 ms) and the WBC cleared them: all 34 back within 2 ms
    lost = detections(s, "board_fault")
    back = detections(s, "board_recovered")
    assert len(lost) == 34 and len(back) == 34
    assert max(e["t_s"] for e in back) - ov[0]["t_s"] <= 0.002
    assert not [e for e in s["faults"]["detected"] if e["reaction"] == "descent"]
    tr = truth(d)
    assert tr["fallen"][:, 0].max() == 0
    log = (d / "cb_wbc_fw.log").read_text()
    assert re.search(r"missed_ticks=4\b", log)
    assert s["faults"]["records_lost"] == 0


def test_joint_process_death_survivors_run_valves_null(tmp_path):
    p, d, s = run(tmp_path, "fault_joint_fw_die", *LEAN)
    assert "died (exit -9), as the scenario scripts" in p.stdout + p.stderr
    tr = truth(d)
    assert tr["t"][-1] >= 2.5 - 0.002  # the emulator and the WBC ran to the end
    m = tr["t"] >= T_FAULT + 0.0002
    assert np.all(tr["valve_current_A"][m] == 0.0)  # no board: every spool centred
    emu = detections(s, "peer_dead", "joint firmware")
    assert len(emu) == 1 and emu[0]["latency_ms"] == 0.0
    # the WBC saw every board go silent within 3 ms and gave up balancing 10 ms later (more
    # than one leg/torso joint locked: DESCENT)
    silent = detections(s, "board_silent")
    assert len({e["target"] for e in silent}) == 34
    assert max(e["latency_ms"] for e in silent if e["reaction"] != "descent") <= 3.0
    desc = [e for e in s["faults"]["detected"] if e["reaction"] == "descent"]
    assert len(desc) == 1 and desc[0]["latency_ms"] <= 12.0, desc
    assert s["faults"]["records_lost"] == 0


def test_fault_names_agree_with_cb_fault():
    """The kind / reaction names of the JSON reports index the CB_FAULT constants."""
    from cbtools.lcm import lcmtypes as cblcm
    src = open(os.path.join(ROOT, "firmware", "apps", "wbc_fw_port.c")).read()

    def table(name):
        body = re.search(name + r"\[\] = \{(.*?)\};", src, re.S).group(1)
        return re.findall(r'"([a-z_?]+)"', body)
    kinds, reactions = table("s_kind_names"), table("s_reaction_names")
    for i, n in enumerate(kinds[1:], start=1):
        assert getattr(cblcm.fault, "KIND_" + n.upper()) == i
    for i, n in enumerate(reactions):
        assert getattr(cblcm.fault, "REACTION_" + n.upper()) == i


def test_supply_drop_detected_within_20_ms_robot_balances(tmp_path):
    p, d, s = run(tmp_path, "fault_supply_drop", *LEAN)
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    tr = truth(d)
    # the emulator's supply really dropped (truth), and the WBC saw it within 20 ms
    sup = tr["supply_Pa"][:, 0]
    assert sup[tr["t"] < T_FAULT].min() > 20.9e6 and sup[tr["t"] > T_FAULT + 0.01].max() < 15.1e6
    det = detections(s, "supply_low")
    assert len(det) == 1 and det[0]["injected"] == 0 and det[0]["reaction"] == "torque_scaled"
    assert 0.0 < det[0]["latency_ms"] <= 20.0
    assert tr["fallen"][:, 0].max() == 0
    assert not [e for e in s["faults"]["detected"] if e["kind"] != "supply_low"]


@pytest.mark.parametrize("name,latency_ms", [("fault_imu_nan", 1.0), ("fault_imu_frozen", 10.0),
                                             ("fault_gyro_bias", 100.0)])
def test_imu_fault_cross_checked_robot_survives_the_push(tmp_path, name, latency_ms):
    """Issue 21: the IMU reads NaN, freezes, or gets a 5 deg/s gyro bias at 1.5 s; push_back's
    120 N chest push follows at 2.0 s. The WBC cross-checks the IMU against the leg kinematics
    (firmware/wbc/wbc_imuchk.h) and balances on the kinematic attitude: no fall, judged on the
    truth. With the check off ("imu_check": {"enable": false}) the same three runs fall at
    2.42, 3.02 and 3.29 s (docs/faults.md)."""
    p, d, s = run(tmp_path, name, *LEAN)
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    tr = truth(d)
    assert tr["fallen"][:, 0].max() == 0 and tr["t"][-1] >= 3.99
    # the fault really reached the WBC's wiring (truth: what the firmware got vs the sensor)
    m = tr["t"] > T_FAULT + 0.001
    wire, sensor = tr["wire_gyro_b"][m], tr["sensor_gyro_b"][m]
    if name == "fault_imu_nan":
        assert np.isnan(wire).all()
    elif name == "fault_imu_frozen":
        assert (wire == wire[0]).all() and np.ptp(sensor, axis=0).max() > 0.05
    else:
        assert np.allclose(wire[:, 1] - sensor[:, 1], np.deg2rad(5.0))
    # detected by the cross-check, within its bound, and the WBC switched to the kinematics
    det = detections(s, "imu_fault")
    assert len(det) == 1 and det[0]["reaction"] == "kin_attitude", s["faults"]
    assert det[0]["injected"] == 0 and 0 <= det[0]["latency_ms"] <= latency_ms, det
    assert not [e for e in s["faults"]["detected"] if e["reaction"] == "descent"], s["faults"]
    # the push did reach the robot (not a vacuous "no fall"), and it was caught
    i = np.searchsorted(tr["t"], [2.0, 2.6, 3.5])
    v = np.linalg.norm(tr["com_vel_w"][:, :2], axis=1)
    assert v[i[0]:i[1]].max() > 0.05 and v[i[2]:].max() < 0.1, (v[i[0]:i[1]].max(),
                                                                 v[i[2]:].max())


def test_descent_lowers_balanced_to_a_crouch(tmp_path):
    """Issue 21: DESCENT where it is really needed (two locked leg joints, > WBC_BOARD_MAX_LOCKED:
    both hip-rotation boards dead) is a balance-aware lowering: on the truth the CoM goes down
    >= 10 cm at <= 0.3 m/s, the CoP stays inside the support polygon, no fall. (Before, DESCENT
    held the robot under board damping and never lowered it.)"""
    from scipy.spatial import ConvexHull
    p, d, s = run(tmp_path, "fault_descent_lower", *LEAN)
    assert p.returncode == 0 and s["pass"], p.stdout + p.stderr
    desc = [e for e in s["faults"]["detected"] if e["reaction"] == "descent"]
    assert len(desc) == 1 and desc[0]["kind"] == "too_many_faults", s["faults"]
    tr = truth(d)
    assert tr["fallen"][:, 0].max() == 0
    # the two dead boards drive no current (locked cylinders), the others are driven
    m = tr["t"] >= desc[0]["t_s"] + 0.002
    jr, jl = joint("r_hip_rot"), joint("l_hip_rot")
    assert np.all(tr["valve_current_A"][m][:, [jr, jl]] == 0.0)
    i0 = np.searchsorted(tr["t"], T_FAULT)
    z = tr["com_w"][:, 2]
    drop = z[i0] - z[i0:].min()
    v = np.linalg.norm(tr["com_vel_w"][i0:], axis=1).max()
    assert drop >= 0.10 and v <= 0.3, (drop, v)  # measured 0.126 m, 0.13 m/s
    assert z[-1] <= z[i0] - 0.10  # it stays in the crouch
    # the true CoP inside the support polygon (hull of the loaded sole corners) at every 5th row
    fz, cp, cop = tr["corner_fz_N"], tr["corner_pos_w"].reshape(-1, 8, 3), tr["cop_w"]
    margins = []
    for i in range(i0, len(tr["t"]), 5):
        on = fz[i] > 1.0
        assert on.sum() >= 3, (tr["t"][i], fz[i])
        eq = ConvexHull(cp[i, on, :2]).equations  # a x + b y + c <= 0 inside
        margins.append(-(eq[:, :2] @ cop[i, :2] + eq[:, 2]).max())
    assert min(margins) > 0.02, min(margins)  # measured 0.089 m
