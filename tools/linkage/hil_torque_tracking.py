#!/usr/bin/env python3
"""Joint torque tracking of a HIL run: the emulator's true joint torque (truth.bin, tau_Nm,
exact geometry) against the WBC's command (wbc.rec, tau_cmd_Nm), during balance mode.

Used for the non-collocated force-sensor comparison (paper §IV-A L2/L3, docs/joint.md):
run once with the default joint image and once with the image built to ignore L2/L3
(`make l2l3-compare` does both and calls this script).

    hil_torque_tracking.py RUN_DIR [RUN_DIR ...]

Per run: for the leg pitch joints (hip flexion, knee, ankle flexion: the load-pin joints) and
for the other joints pooled, the mean error (bias), the RMS error in N m and the RMS error
relative to the RMS command; and the true CoM's largest horizontal excursion. The command is held (zero-order) and compared with the torque
`--delay-ms` later (default 1 ms: one WBC period of transport), so the bias is the static
part the sensor kinematics cause and the RMS also holds the force loop's dynamic lag.
"""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
from cbtools.hil import metrics

PITCH = ("r_hip_flex", "r_knee", "r_ankle_flex", "l_hip_flex", "l_knee", "l_ankle_flex")
MODE_BALANCE = 4


def joint_names():
    import xml.etree.ElementTree as ET
    urdf = os.path.join(HERE, "..", "..", "proto", "model", "cb.urdf")
    return [j.get("name") for j in ET.parse(urdf).getroot().findall("joint")]


def analyse(run_dir, delay_s):
    tr = metrics.Truth(run_dir)
    wbc = metrics.load_recorder(run_dir)
    if wbc is None:
        raise SystemExit(f"{run_dir}: no wbc.rec (is this a HIL run directory?)")
    if tr["t_s"].size == 0:
        raise SystemExit(f"{run_dir}: empty truth.bin")
    tw = wbc.t_us * 1e-6
    bal = wbc["mode"] == MODE_BALANCE
    if not bal.any():
        raise SystemExit(f"{run_dir}: the WBC never reached balance mode")
    tc = wbc["tau_cmd_Nm"]
    t = tr["t_s"]
    k = np.searchsorted(tw, t - delay_s, side="right") - 1
    ok = (k >= 0) & (t - delay_s >= tw[bal].min() + 0.2)  # 0.2 s into balance
    k = k[ok]
    ok_bal = bal[k]
    k = k[ok_bal]
    tau_true = tr["tau_Nm"][ok][ok_bal]
    tau_cmd = tc[k]
    names = joint_names()
    res = {"run": run_dir, "samples": int(len(k)), "joints": {}}
    err = tau_true - tau_cmd
    for i, n in enumerate(names):
        e, c = err[:, i], tau_cmd[:, i]
        res["joints"][n] = {"bias_Nm": float(e.mean()), "rms_Nm": float(np.sqrt((e ** 2).mean())),
                            "rms_cmd_Nm": float(np.sqrt((c ** 2).mean()))}
    pit = [names.index(n) for n in PITCH]
    oth = [i for i in range(len(names)) if i not in pit]
    for key, idx in (("pitch", pit), ("other", oth)):
        e, c = err[:, idx], tau_cmd[:, idx]
        res[key] = {"rms_Nm": float(np.sqrt((e ** 2).mean())),
                    "rel": float(np.sqrt((e ** 2).mean()) / np.sqrt((c ** 2).mean()))}
    com = tr["com_w"][ok][ok_bal][:, :2]
    com0 = np.median(com[: max(1, len(com) // 30)], axis=0)
    res["com_truth_max_dev_m"] = float(np.max(np.linalg.norm(com - com0, axis=1)))
    res["fallen"] = bool(tr["fallen"].max() > 0)
    return res


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--delay-ms", type=float, default=1.0)
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    out = []
    for r in a.runs:
        res = analyse(r, a.delay_ms * 1e-3)
        out.append(res)
        print(f"{r}: {res['samples']} samples in balance")
        print(f"  {'joint':<14}{'bias N m':>10}{'RMS err N m':>13}{'RMS cmd N m':>13}")
        for n in PITCH:
            j = res["joints"][n]
            print(f"  {n:<14}{j['bias_Nm']:>10.2f}{j['rms_Nm']:>13.2f}{j['rms_cmd_Nm']:>13.2f}")
        print(f"  leg pitch joints: RMS error {res['pitch']['rms_Nm']:.2f} N m "
              f"({100 * res['pitch']['rel']:.1f} % of the RMS command); other joints "
              f"{res['other']['rms_Nm']:.2f} N m ({100 * res['other']['rel']:.1f} %)")
        print(f"  true CoM: largest horizontal excursion {1e3 * res['com_truth_max_dev_m']:.1f} mm "
              f"from its value at the start of balance; fallen: {res['fallen']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
