"""Pass/fail metrics of a HIL run, from the run's own records:

- truth.bin / truth.json: emulator ground truth (float64 rows, deterministic);
- lcm.log: what the WBC published (CB_WBC: CoM estimate and target, desired CoP, f̄_S).

Each scenario's "pass" block (docs/scenarios.md) names the criteria that apply.
"""
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "lcm"))

G = 9.81


class Truth:
    def __init__(self, run_dir):
        with open(os.path.join(run_dir, "truth.json")) as f:
            meta = json.load(f)
        n = meta["n_cols"]
        raw = np.fromfile(os.path.join(run_dir, "truth.bin"), dtype=np.float64)
        self.d = raw[: (raw.size // n) * n].reshape(-1, n) if n else np.zeros((0, 1))
        self.cols, i = {}, 0
        for name, k in meta["columns"]:
            self.cols[name] = (i, i + k)
            i += k

    def __getitem__(self, k):
        a, b = self.cols[k]
        return self.d[:, a:b] if b - a > 1 else self.d[:, a]


def load_recorder(run_dir):
    """CB_WBC messages from the WBC's flight recorder (wbc.rec: u32 length + LCM-encoded
    cblcm.wbc_state, in lockstep order): the deterministic source for the metrics."""
    path = os.path.join(run_dir, "wbc.rec")
    if not os.path.exists(path):
        return None
    import cblog
    data = open(path, "rb").read()
    msgs, i = [], 0
    while i + 4 <= len(data):
        n = int.from_bytes(data[i:i + 4], "little")
        if i + 4 + n > len(data):
            break
        msgs.append(cblog.decode(data[i + 4:i + 4 + n]))
        i += 4 + n
    if not msgs:
        return None
    cls = type(msgs[0])
    return cblog.Channel(name="CB_WBC", type=cls, recv_utime=np.zeros(len(msgs), np.int64),
                         fields=cblog._stack(cls, msgs))


def load_wbc(run_dir):
    path = os.path.join(run_dir, "lcm.log")
    if not os.path.exists(path):
        return None
    import cblog
    log = cblog.load(path, channels=["CB_WBC"])
    try:
        return log["CB_WBC"]
    except KeyError:
        return None


def _lead_s(t, lead, lag, t0, t1):
    """Time by which `lead` leads `lag` (cross-correlation peak) inside [t0, t1]."""
    m = (t >= t0) & (t <= t1)
    if m.sum() < 20:
        return float("nan")
    a = lead[m] - lead[m].mean()
    b = lag[m] - lag[m].mean()
    dt = float(np.median(np.diff(t[m])))
    c = np.correlate(b, a, mode="full")  # peak at +k: b(t) ~ a(t - k dt)
    k = int(np.argmax(c)) - (len(a) - 1)
    return k * dt


def evaluate(s, run_dir, short=False):
    crit = s.get("pass", {})
    tr = Truth(run_dir)
    out = {"metrics": {}, "checks": {}}
    m, ck = out["metrics"], out["checks"]
    t = tr["t_s"]
    if t.size == 0:
        out["pass"] = False
        out["error"] = "no truth records"
        return out
    m["sim_time_s"] = float(t[-1])
    pushes = [p for p in s.get("pushes", []) if p["t_s"] < t[-1]]
    fallen = bool(tr["fallen"].max() > 0)
    m["fallen"] = fallen
    if crit.get("no_fall", True):
        ck["no_fall"] = not fallen
    total_mass = None
    wbc = load_recorder(run_dir)
    lcm_wbc = load_wbc(run_dir)
    m["wbc_cycles"] = int(len(wbc.t_us)) if wbc is not None else 0
    # the LCM log (plots, lcm-spy) should carry every cycle too; reported, not a metric
    out["lcm_wbc_messages"] = int(len(lcm_wbc.t_us)) if lcm_wbc is not None else 0
    if wbc is not None and len(wbc.t_us):
        tw = wbc.t_us * 1e-6
        mode = wbc["mode"]
        bal = mode == 4  # cblcm.command.MODE_BALANCE
        cop = wbc["cop_des_w"]
        com = wbc["com_w"]
        com_des = wbc["com_des_w"]
        fS = wbc["f_S_des_N"]
        fz_sum = fS[:, :, 2].sum(axis=1)
        act = mode >= 3
        if act.any():
            total_mass = float(-np.median(fz_sum[act]) / G)
        if "cop_limit_m" in crit and bal.any():
            m["cop_des_max_abs_x_m"] = float(np.abs(cop[bal, 0]).max())
            m["cop_des_max_abs_y_m"] = float(np.abs(cop[bal, 1]).max())
            ck["cop_within_limit"] = bool(max(m["cop_des_max_abs_x_m"], m["cop_des_max_abs_y_m"])
                                          <= crit["cop_limit_m"] + 1e-9)
        if "fz_sum_rel" in crit and bal.any():
            mg = 93.7 * G
            rel = np.abs(fz_sum[bal] + mg) / mg
            m["fz_sum_rel_median"] = float(np.median(rel))
            m["fz_sum_rel_p95"] = float(np.percentile(rel, 95))
            m["fz_sum_rel_max"] = float(rel.max())
            ck["fz_sum_is_minus_mg"] = bool(m["fz_sum_rel_p95"] <= crit["fz_sum_rel"])
        if "com_settle_m" in crit and pushes:
            settle = []
            err = np.hypot(com[:, 0] - com_des[:, 0], com[:, 1] - com_des[:, 1])
            for p in pushes:
                t_end = p["t_s"] + p["duration_s"]
                w = tw >= t_end
                ok = w & (err <= crit["com_settle_m"])
                # settled = from some time on, error stays below the bound until the next push
                nxt = min([q["t_s"] for q in pushes if q["t_s"] > p["t_s"]] + [tw[-1]])
                win = w & (tw <= nxt)
                bad_after = np.where(win & ~ok)[0]
                t_settle = (tw[bad_after[-1]] - t_end) if bad_after.size else 0.0
                if bad_after.size and bad_after[-1] == np.where(win)[0][-1]:
                    t_settle = float("inf")  # never settled inside the window
                settle.append(float(t_settle))
                m.setdefault("com_max_error_m", []).append(float(err[win].max()))
            m["com_settle_s"] = settle
            ck["com_settles"] = bool(all(x <= crit.get("com_settle_s", 3.0) for x in settle))
        if "com_rms_m" in crit:
            trj = s.get("trajectories", [])
            w = bal.copy()
            if trj:
                w &= (tw >= trj[0]["t_s"] + 0.5) & (tw <= trj[0]["t_stop_s"])
            e = com[w] - com_des[w]
            m["com_rms_error_m"] = float(np.sqrt((e ** 2).sum(axis=1).mean())) if w.any() else float("nan")
            m["com_rms_error_z_m"] = float(np.sqrt((e[:, 2] ** 2).mean())) if w.any() else float("nan")
            m["com_des_z_ptp_m"] = float(np.ptp(com_des[w, 2])) if w.any() else 0.0
            ck["com_tracking"] = bool(m["com_rms_error_m"] <= crit["com_rms_m"])
        if "foot_rms_m" in crit and "task_active" in wbc.keys():
            trj = [x for x in s.get("trajectories", []) if x.get("kind") == "task_sine"]
            slot = {"r_hand_point": 0, "l_hand_point": 1, "r_sole_center": 2,
                    "l_sole_center": 3}[trj[0]["frame"]] if trj else 2
            w = (wbc["task_active"][:, slot] == 1)
            if trj:
                w &= tw >= trj[0]["t_s"] + 1.0
            e = wbc["task_pos_w"][w, slot] - wbc["task_des_w"][w, slot]
            m["foot_rms_error_m"] = float(np.sqrt((e ** 2).sum(axis=1).mean())) if w.any() else float("nan")
            m["foot_rms_error_xyz_m"] = [float(x) for x in np.sqrt((e ** 2).mean(axis=0))] if w.any() else []
            m["foot_target_ptp_m"] = [float(x) for x in np.ptp(wbc["task_des_w"][w, slot], axis=0)] if w.any() else []
            ck["foot_tracks"] = bool(w.any() and m["foot_rms_error_m"] <= crit["foot_rms_m"])
            if "com_over_support_m" in crit and w.any():
                exy = np.hypot(com[w, 0], com[w, 1])  # Σ_W origin = support foot centre
                m["com_from_support_centre_rms_m"] = float(np.sqrt((exy ** 2).mean()))
                ck["com_over_support"] = bool(m["com_from_support_centre_rms_m"] <= crit["com_over_support_m"])
        if crit.get("cop_leads_com") and pushes:
            leads = []
            for p in pushes:
                leads.append(_lead_s(tw, cop[:, 0], com[:, 0], p["t_s"], p["t_s"] + 3.0))
            m["cop_leads_com_s"] = leads
            ck["cop_leads_com"] = bool(all(x > 0 for x in leads))
    if crit.get("foot_lifts_off"):
        c = tr["sole_contact"]
        after = t >= (pushes[0]["t_s"] if pushes else 0.0)
        lifted = after & (c.min(axis=1) == 0) & (c.max(axis=1) == 1)
        m["single_support_s"] = float(lifted.sum() * np.median(np.diff(t)))
        ck["foot_lifts_off"] = bool(m["single_support_s"] > 0.01)
    if crit.get("ends_balanced"):
        tail = t >= t[-1] - 0.5
        c = tr["sole_contact"]
        m["end_com_speed_m_s"] = float(np.abs(tr["com_vel_w"][tail]).max())
        ck["ends_balanced"] = bool(c[tail].min() == 1 and m["end_com_speed_m_s"] < 0.02
                                   and not fallen)
    if crit.get("segment_yields_first") and pushes:
        p0 = pushes[0]
        f = np.array(p0["force_N"], float)
        u = f / np.linalg.norm(f)
        w = (t >= p0["t_s"]) & (t <= p0["t_s"] + 3.0)
        i0 = np.argmax(t >= p0["t_s"])
        seg = (tr["push_point_w"][w] - tr["push_point_w"][i0]) @ u
        comd = (tr["com_w"][w] - tr["com_w"][i0]) @ u
        tw_ = t[w]
        m["segment_peak_t_s"] = float(tw_[np.argmax(seg)] - p0["t_s"])
        m["com_peak_t_s"] = float(tw_[np.argmax(comd)] - p0["t_s"])
        m["segment_peak_m"] = float(seg.max())
        m["com_peak_m"] = float(comd.max())
        # onset: first time each displacement along the push passes 1 cm
        thr = crit.get("yield_threshold_m", 0.01)
        m["segment_onset_t_s"] = float(tw_[np.argmax(seg >= thr)] - p0["t_s"]) if seg.max() >= thr else float("inf")
        m["com_onset_t_s"] = float(tw_[np.argmax(comd >= thr)] - p0["t_s"]) if comd.max() >= thr else float("inf")
        ck["segment_yields_first"] = bool(m["segment_onset_t_s"] < m["com_onset_t_s"]
                                          and m["segment_peak_m"] > m["com_peak_m"])
    if crit.get("legs_stay_put"):
        ends = [p["t_s"] + p["duration_s"] for p in s.get("pushes", [])]
        ends += [h.get("t_stop_s", 0.0) for h in s.get("hands", [])]
        t_end = max(ends)
        late = t >= t_end + 1.0
        dq = tr["dq_rad_s"][:, :14]
        m["leg_max_speed_after_1s_deg_s"] = float(np.degrees(np.abs(dq[late]).max()))
        q = tr["q_rad"][:, :14]
        m["leg_displacement_by_push_deg"] = float(np.degrees(np.abs(q[late][0] - q[0]).max()))
        drift = np.abs(q[late][-1] - q[late][0]) / max(t[late][-1] - t[late][0], 1e-9)
        m["leg_drift_after_1s_deg_s"] = float(np.degrees(drift.max()))
        ck["legs_stay_put"] = bool(m["leg_drift_after_1s_deg_s"] < crit.get("drift_deg_s", 1.0)
                                   and m["leg_displacement_by_push_deg"] > 1.0)
    if "torso_rms_rad" in crit:
        js = [x for x in s.get("trajectories", []) if x.get("kind") == "joint_sine"]
        if js:
            import xml.etree.ElementTree as ET
            names = [j.get("name") for j in ET.parse(os.path.join(HERE, "..", "..", "proto", "model",
                                                                    "cb.urdf")).getroot().findall("joint")]
            jt = js[0]
            j = names.index(jt["joint"])
            q = tr["q_rad"][:, j]
            i0 = int(np.argmax(t >= jt["t_s"]))
            w = (t >= jt["t_s"] + 0.5) & (t < min(jt["t_stop_s"], t[-1]))
            ref = q[i0] + jt["amplitude_rad"] * np.sin(2 * np.pi * jt["freq_hz"] * (t - jt["t_s"]))
            m["joint_traj_rms_rad"] = float(np.sqrt(((q[w] - ref[w]) ** 2).mean())) if w.any() else float("nan")
            m["joint_traj_ptp_rad"] = float(np.ptp(q[w])) if w.any() else 0.0
            ck["torso_tracks"] = bool(m["joint_traj_rms_rad"] <= crit["torso_rms_rad"])
    if "arm_moves_m" in crit:
        hp = tr["hand_point_w"]
        act_ = np.linalg.norm(tr["ext_force_w"], axis=1) > 0
        m["hand_travel_m"] = float(np.ptp(hp[act_, 0])) if act_.any() else 0.0
        m["hand_force_max_N"] = float(np.linalg.norm(tr["ext_force_w"], axis=1).max())
        ck["arm_moves"] = bool(m["hand_travel_m"] >= crit["arm_moves_m"])
    if total_mass is not None:
        m["mass_from_fz_kg"] = total_mass
    out["pass"] = bool(ck) and all(ck.values())
    return out


def format_summary(r):
    lines = [f"hil: {r['scenario']} ({r['paper']}): {'PASS' if r.get('pass') else 'FAIL'}"]
    for k, v in sorted(r.get("checks", {}).items()):
        lines.append(f"  {'ok  ' if v else 'FAIL'} {k}")
    for k, v in sorted(r.get("metrics", {}).items()):
        if isinstance(v, float):
            v = f"{v:.4g}"
        elif isinstance(v, list):
            v = "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
        lines.append(f"       {k} = {v}")
    for k in ("rtf", "wall_s"):
        if k in r:
            lines.append(f"       {k} = {r[k]:.3g}")
    for b, v in r.get("bus_load", {}).items():
        lines.append(f"       CAN {b}: {v['frames']} frames, load {100 * v['load_worst']:.1f} % "
                     f"(worst-case stuffing)")
    return "\n".join(lines)
