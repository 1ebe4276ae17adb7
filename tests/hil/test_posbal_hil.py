"""Issue 14: the position-based baseline in the real HIL (cb_wbc_fw selects it from the
scenario's "controller", the boards run their position mode over CAN). Its sanity scenario,
graded on the emulator's truth: it stands, survives a small push, and its sensor chain is the
one it claims: the ZMP it computes from the foot F/T block of the wiring is the true CoP."""
import csv
import json

import numpy as np

from hilrun import run_hil


def _truth(d):
    meta = json.loads((d / "truth.json").read_text())
    raw = np.fromfile(d / "truth.bin").reshape(-1, meta["n_cols"])
    cols, i = {}, 0
    for name, k in meta["columns"]:
        cols[name] = raw[:, i:i + k] if k > 1 else raw[:, i]
        i += k
    return cols


def test_position_baseline_stands_and_survives_a_push(tmp_path):
    p, d = run_hil(tmp_path, "posbal_sanity", "--no-plots", "--lean")
    assert p.returncode == 0, p.stdout + p.stderr
    s = json.loads((d / "summary.json").read_text())
    assert s["controller"] == "position"
    # the verdict is the truth's: no fall, CoM settles after the push, CoP inside the support
    assert s["pass"] is True, s.get("reasons")
    assert s["checks"] == {"no_fall": True, "com_settles": True, "cop_inside_support": True}
    assert "POSITION-BASED baseline" in (d / "cb_wbc_fw.log").read_text()
    T = _truth(d)
    t = T["t_s"]
    # the push really happened (40 N half-sine at the chest)
    assert T["push_force_w"][:, 0].min() < -39.0
    # position servos: the arms hold their start angles (the compliant WBC lets them hang)
    q = T["q_rad"]
    assert np.abs(q[:, 17:31] - q[0, 17:31]).max() < 0.03
    # the sensed ZMP (foot F/T sensors, posbal.csv) is the true CoP of the ground forces, in
    # the support frame (origin between the sole centres at the start, world axes)
    rows = list(csv.DictReader(open(d / "posbal.csv")))
    ts = np.array([float(r["t_s"]) for r in rows])
    zs = np.array([[float(r["zmp_s_x"]), float(r["zmp_s_y"])] for r in rows])
    mid0 = T["sole_center_w"].reshape(-1, 2, 3).mean(axis=1)[0]
    i = np.clip(np.searchsorted(t, ts - 1e-7), 0, len(t) - 1)
    cop = T["cop_w"][i, :2] - mid0[:2]
    err = np.abs(zs - cop)[ts > 0.2]
    assert err.max() < 0.01, err.max()  # sensor sample vs truth row: at most 1 ms apart
    # the F/T normal forces carry the robot's weight while it stands still (before the push)
    fz = np.array([float(r["fz_r"]) + float(r["fz_l"]) for r in rows])
    quiet = (ts > 1.0) & (ts < 1.45)
    mg = json.loads((d / "truth.json").read_text())["mass_kg"] * 9.81
    assert abs(fz[quiet].mean() - mg) < 0.01 * mg
