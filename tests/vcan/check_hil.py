#!/usr/bin/env python3
"""Host-side check of the firmware images' run over real SocketCAN inside QEMU (test-vcan).

    tests/vcan/check_hil.py DIR     (DIR: candump.log, wbc.rec, truth.bin/json, logs)

The candump -l trace (can-utils, kernel time stamps) is read with python-can and decoded with
cantools from proto/cb.dbc (independent of the firmware's codec), then compared with what the
run itself recorded: one command frame per bus and one state frame per joint for every WBC
cycle, sequence counters in order, commanded torques equal to the WBC's flight recorder,
reported joint angles equal to the emulator's ground truth."""
import os
import sys

import can
import cantools
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
from cbtools.hil import metrics

BUSES = ["r_leg", "l_leg", "torso_neck", "r_arm", "l_arm"]


def main(d):
    db = cantools.database.load_file(os.path.join(ROOT, "proto", "cb.dbc"))
    rec = metrics.load_recorder(d)
    truth = metrics.Truth(d)
    n = len(rec.t_us)
    problems = []
    cmds = {b: [] for b in BUSES}
    states = {}
    for msg in can.LogReader(os.path.join(d, "candump.log")):
        m = db.get_message_by_frame_id(msg.arbitration_id)
        sig = m.decode(msg.data)
        if m.name.startswith("CMD_"):
            cmds[msg.channel].append((m, sig))
        else:
            states.setdefault(m.name, []).append(sig)
    print(f"{n} WBC cycles recorded; trace: "
          + ", ".join(f"{b} {len(cmds[b])} cmds" for b in BUSES)
          + f"; {len(states)} joints reporting")
    if n < 1000:
        problems.append(f"only {n} WBC cycles")
    for b in BUSES:
        if len(cmds[b]) != n:
            problems.append(f"{b}: {len(cmds[b])} command frames for {n} cycles")
        seq = [s["Seq"] for _, s in cmds[b]]
        if any((y - x) % 256 != 1 for x, y in zip(seq, seq[1:])):
            problems.append(f"{b}: command sequence counter not consecutive")
    if len(states) != 34:
        problems.append(f"{len(states)} joints sent states, expected 34")
    for name, lst in states.items():
        if len(lst) != n:
            problems.append(f"{name}: {len(lst)} state frames for {n} cycles")
    # commanded torques == the WBC's own record, cycle by cycle (wire scale 0.05 N m)
    worst_tau = 0.0
    for b, bus in enumerate(BUSES):
        for k, (m, sig) in enumerate(cmds[bus][:n]):
            for key, val in sig.items():
                if key.endswith("_TauDes"):
                    jn = key[: -len("_TauDes")].lower()
                    j = JOINTS.index(jn)
                    worst_tau = max(worst_tau, abs(val - rec["tau_cmd_Nm"][k, j]))
    print(f"commanded torque vs WBC record: worst |diff| {worst_tau:.4f} N m (wire step 0.05)")
    if worst_tau > 0.0251:
        problems.append(f"commanded torques differ from the WBC record by {worst_tau:.4f} N m")
    # reported joint angles == emulator truth at the same cycle
    q_true = truth["q_rad"]
    worst_q = 0.0
    for name, lst in states.items():
        j = JOINTS.index(name[len("STATE_"):].lower())
        q = np.array([s["Q"] for s in lst[: min(n, len(q_true))]])
        worst_q = max(worst_q, float(np.abs(q - q_true[: len(q), j]).max()))
    print(f"reported joint angle vs emulator truth: worst |diff| {worst_q:.2e} rad")
    if worst_q > 2e-3:
        problems.append(f"reported angles differ from truth by {worst_q:.2e} rad")
    fallen = bool(truth["fallen"].max() > 0)
    print(f"robot {'FELL' if fallen else 'stayed up'} over {truth['t_s'][-1]:.2f} s simulated")
    if fallen:
        problems.append("the robot fell")
    for p in problems:
        print("PROBLEM:", p)
    return 1 if problems else 0


def _joints():
    import xml.etree.ElementTree as ET
    root = ET.parse(os.path.join(ROOT, "proto", "model", "cb.urdf")).getroot()
    return [j.get("name") for j in root.findall("joint")]


JOINTS = _joints()

if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
