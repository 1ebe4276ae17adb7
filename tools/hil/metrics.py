"""Pass/fail of a HIL run, judged on what physically happened.

Two records, two roles:

- truth.bin / truth.json: the emulator's ground truth (float64 rows, deterministic): the real
  CoM, CoP and sole/corner forces, the applied joint torques, where the soles and their corners
  are. **Every pass/fail criterion is computed from it.**
- wbc.rec: the WBC's flight recorder (every CB_WBC message, in lockstep order): what the
  controller wanted (CoM target, desired CoP and contact forces, torque commands), its CoM
  estimate and its mode. It gives the targets and the evaluation windows (the mode), and the
  *desired-quantity* numbers, which are reported beside the truth (`reported`) and drawn in the
  paper's figures, but never decide a pass: a desired CoP that the controller clamps to
  ±0.135 m cannot fail a ±0.135 m limit.

Truth is compared with the controller's numbers in the controller's own frame Σ_W (§IV-B):
origin at the centre between the true sole centres of the feet the WBC uses as support, z up
(true vertical), x along the mean true heading of those feet. The WBC builds the same frame
from its estimates, so the difference is its estimation error (reported as `com_est_*`).

A criterion the scenario names and that cannot be evaluated (missing or empty record, a mode
never reached, no push inside the run, ...) is a FAIL with its reason in `reasons`, never a
skip. docs/scenarios.md lists the criteria and the quality bounds.
"""
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))

G = 9.81
MODE_GCOMP_HUNG, MODE_GCOMP, MODE_BALANCE = 2, 3, 4  # cblcm.command.MODE_*
MODE_NAMES = {1: "IDLE", 2: "GCOMP_HUNG", 3: "GCOMP", 4: "BALANCE", 5: "FAULT"}
#: joint index ranges of cb_model.h's joint order, by class (torque tracking is reported per class)
JOINT_CLASSES = {"leg": range(0, 14), "torso": range(14, 17), "arm": range(17, 31),
                 "neck": range(31, 34)}
#: contact point j -> sole (cb_contacts: 0-3 right sole, 4-7 left sole)
CONTACT_SOLE = np.array([0, 0, 0, 0, 1, 1, 1, 1])
#: task slots of wbc_state (r_hand, l_hand, r_sole, l_sole) -> sole index for the sole slots
TASK_SLOTS = {"r_hand_point": 0, "l_hand_point": 1, "r_sole_center": 2, "l_sole_center": 3}
#: skip this long after entering the evaluated mode (the switch transient)
MODE_SETTLE_S = 0.2


def joint_index(name):
    """Index of a joint in cb_model.h's order (the URDF's joint order)."""
    import xml.etree.ElementTree as ET
    urdf = os.path.join(HERE, "..", "..", "proto", "model", "cb.urdf")
    return [j.get("name") for j in ET.parse(urdf).getroot().findall("joint")].index(name)


class Unevaluable(Exception):
    """A named criterion has no data to be judged on: the run fails with this reason."""


# ---- records --------------------------------------------------------------------------------

class Truth:
    def __init__(self, run_dir):
        meta_p, bin_p = os.path.join(run_dir, "truth.json"), os.path.join(run_dir, "truth.bin")
        for p in (meta_p, bin_p):
            if not os.path.exists(p):
                raise Unevaluable(f"{os.path.basename(p)} missing (the emulator's ground truth)")
        with open(meta_p) as f:
            meta = json.load(f)
        n = meta["n_cols"]
        raw = np.fromfile(bin_p, dtype=np.float64)
        if not n or raw.size < n:
            raise Unevaluable("truth.bin is empty (no emulator step recorded)")
        self.d = raw[: (raw.size // n) * n].reshape(-1, n)
        self.mass_kg = float(meta.get("mass_kg", 93.7))
        self.cols, i = {}, 0
        for name, k in meta["columns"]:
            self.cols[name] = (i, i + k)
            i += k

    def __contains__(self, k):
        return k in self.cols

    def __getitem__(self, k):
        if k not in self.cols:
            raise Unevaluable(f"truth.bin has no column '{k}' (a run from an older emulator?)")
        a, b = self.cols[k]
        return self.d[:, a:b] if b - a > 1 else self.d[:, a]


def load_recorder(run_dir):
    """CB_WBC messages from the WBC's flight recorder (wbc.rec: u32 length + LCM-encoded
    cblcm.wbc_state, in lockstep order): the deterministic record of the controller."""
    from cbtools.hil import records
    from cbtools.lcm import cblog
    msgs = records.messages(run_dir, strict=False)
    if not msgs:
        return None
    cls = type(msgs[0])
    return cblog.Channel(name="CB_WBC", type=cls, recv_utime=np.zeros(len(msgs), np.int64),
                         fields=cblog._stack(cls, msgs))


def load_wbc(run_dir):
    """CB_WBC as published on LCM (lcm.log), for the plots; None if absent."""
    path = os.path.join(run_dir, "lcm.log")
    if not os.path.exists(path):
        return None
    from cbtools.lcm import cblog
    log = cblog.load(path, channels=["CB_WBC"])
    try:
        return log["CB_WBC"]
    except KeyError:
        return None


# ---- geometry -------------------------------------------------------------------------------

def hull_ccw(pts):
    """Convex hull (Andrew's monotone chain) of 2-D points, counter-clockwise, no duplicates."""
    p = sorted(set(map(tuple, np.round(pts, 12))))
    if len(p) < 3:
        return np.array(p)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


def hull_margin(h, x):
    """Signed distance of point x to the boundary of the CCW convex polygon h: positive inside,
    negative outside (for an outside point: minus the largest edge-line distance, a lower
    bound of the true distance that is exact near an edge)."""
    if len(h) < 3:
        return -np.inf
    a, b = h, np.roll(h, -1, axis=0)
    e = b - a
    n = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]  # inward
    return float(((x - a) * n).sum(axis=1).min())


# ---- the run being judged -------------------------------------------------------------------

class Run:
    """Lazy access to a run's records, aligned on the WBC's ticks, with clear reasons when a
    record or a window a criterion needs is not there."""

    def __init__(self, s, run_dir, short=False):
        self.s, self.dir, self.short = s, run_dir, short
        self._truth = self._rec = self._frame = None
        self._windows = {}

    @property
    def truth(self):
        if self._truth is None:
            self._truth = Truth(self.dir)
        return self._truth

    @property
    def rec(self):
        if self._rec is None:
            if not os.path.exists(os.path.join(self.dir, "wbc.rec")):
                raise Unevaluable("wbc.rec missing (the WBC flight recorder: targets, modes)")
            r = load_recorder(self.dir)
            if r is None or len(r.t_us) == 0:
                raise Unevaluable("wbc.rec is empty (the WBC never ran a cycle)")
            self._rec = r
        return self._rec

    @property
    def tw(self):
        return self.rec.t_us * 1e-6

    @property
    def t_end(self):
        return float(self.truth["t_s"][-1])

    def idx(self, lag_s=0.0):
        """Truth row of each WBC tick (+ lag): the WBC at tick k read the sensors of tick k."""
        t = self.truth["t_s"]
        i = np.searchsorted(t, self.tw + lag_s - 1e-7)
        return np.clip(i, 0, len(t) - 1)

    def at(self, col, lag_s=0.0):
        return self.truth[col][self.idx(lag_s)]

    def pushes(self, need_after_s=0.0, what="this criterion"):
        """Scripted pushes that start and end inside the run, with need_after_s of run left."""
        ps = self.s.get("pushes", [])
        inside = [p for p in ps if p["t_s"] + p["duration_s"] + need_after_s <= self.t_end + 1e-9]
        if not inside:
            why = "the scenario has no push" if not ps else (
                f"no push ends at least {need_after_s:g} s before the run's end "
                f"({self.t_end:.2f} s; pushes at {', '.join('%g' % p['t_s'] for p in ps)} s)")
            raise Unevaluable(f"no push inside the run for {what}: {why}")
        return inside

    def window(self, modes=(MODE_BALANCE,), what="this criterion"):
        """WBC ticks in one of `modes`, MODE_SETTLE_S after entering it (a fresh copy: the
        criteria narrow it in place)."""
        key = tuple(modes)
        if key not in self._windows:
            self._windows[key] = self._window(modes, what)
        return self._windows[key].copy()

    def _window(self, modes, what):
        mode = self.rec["mode"]
        w = np.isin(mode, modes)
        if not w.any():
            names = "/".join(MODE_NAMES.get(m, str(m)) for m in modes)
            seen = sorted({MODE_NAMES.get(int(m), str(m)) for m in np.unique(mode)})
            raise Unevaluable(f"mode {names} never reached (modes seen: {', '.join(seen)}) "
                              f"for {what}")
        tw = self.tw
        t_enter = np.full(len(tw), np.inf)
        last = -np.inf
        for i in range(len(tw)):  # time each contiguous stretch of the mode began
            if w[i] and (i == 0 or not w[i - 1]):
                last = tw[i]
            t_enter[i] = last if w[i] else np.inf
        return w & (tw >= t_enter + MODE_SETTLE_S)

    def frame(self):
        """Σ_W from truth at each WBC tick: origin (n, 3), yaw psi (n,)."""
        if self._frame is None:
            ca = self.rec["contact_active"].astype(bool)
            use = np.stack([(ca & (CONTACT_SOLE == s)).any(axis=1) for s in (0, 1)], axis=1)
            use[~use.any(axis=1)] = True  # no contact: both soles (as the WBC does)
            c = self.at("sole_center_w").reshape(-1, 2, 3)
            x = self.at("sole_x_w").reshape(-1, 2, 3)
            k = use.sum(axis=1)[:, None]
            org = (c * use[:, :, None]).sum(axis=1) / k
            hx = (x[:, :, 0] * use).sum(axis=1)
            hy = (x[:, :, 1] * use).sum(axis=1)
            self._frame = (org, np.arctan2(hy, hx))
        return self._frame

    def to_sw(self, p_w):
        """World points (n, 3), one per WBC tick -> Σ_W."""
        org, psi = self.frame()
        d = p_w - org
        c, s = np.cos(psi), np.sin(psi)
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)

    def com_true_sw(self):
        return self.to_sw(self.at("com_w"))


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


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if np.size(x) else float("nan")


# ---- criteria: each reads truth; desired numbers go to `rep` ---------------------------------
# fn(run, crit, m, rep) -> (ok, reason or None); raise Unevaluable when it cannot be judged.

def c_no_fall(r, crit, m, rep):
    fallen = r.truth["fallen"] > 0
    m["fallen"] = bool(fallen.any())
    if fallen.any():
        t = float(r.truth["t_s"][np.argmax(fallen)])
        return False, f"the emulator's fall detector fired at t = {t:.3f} s"
    return True, None


def c_com_settles(r, crit, m, rep):
    bound, t_max = crit["com_settle_m"], crit.get("com_settle_s", 3.0)
    pushes = r.pushes(need_after_s=1.0, what="com_settles")
    r.window(what="com_settles")
    tw, des = r.tw, r.rec["com_des_w"]
    com = r.com_true_sw()
    ref = crit.get("com_settle_ref", "desired")
    err_des = np.hypot(com[:, 0] - des[:, 0], com[:, 1] - des[:, 1])
    est = r.rec["com_w"]
    err_est = np.hypot(est[:, 0] - des[:, 0], est[:, 1] - des[:, 1])
    starts = sorted(p["t_s"] for p in r.s.get("pushes", []))
    settle, peak, settle_est, bad = [], [], [], []
    for p in pushes:
        t_end = p["t_s"] + p["duration_s"]
        err = err_des
        if ref == "rest":
            # back to where the true CoM rested before the push: with a CoM offset the
            # controller is not told about (model error), the true CoM rests off the target
            before = (tw >= p["t_s"] - 0.25) & (tw < p["t_s"])
            if not before.any():
                raise Unevaluable(f"com_settles: no record in the 0.25 s before the push at "
                                  f"{p['t_s']:g} s (com_settle_ref: rest)")
            c0 = com[before, :2].mean(axis=0)
            err = np.hypot(com[:, 0] - c0[0], com[:, 1] - c0[1])
        nxt = min([t for t in starts if t > p["t_s"]] + [tw[-1]])
        win = (tw >= t_end) & (tw <= nxt)
        for e, out in ((err, settle), (err_est, settle_est)):
            over = np.where(win & (e > bound))[0]
            ts = float(tw[over[-1]] - t_end) if over.size else 0.0
            if over.size and over[-1] == np.where(win)[0][-1]:
                ts = float("inf")  # still outside the bound when the window ends
            out.append(ts)
        if not win.any():
            raise Unevaluable(f"com_settles: no WBC record after the push at {p['t_s']:g} s "
                              f"(wbc.rec ends at t = {tw[-1]:.3f} s)")
        peak.append(float(err[win].max()))
        seen_s = float(tw[np.where(win)[0][-1]] - t_end)
        if settle[-1] <= t_max and settle[-1] + 0.5 > seen_s:
            bad.append(f"push at {p['t_s']:g} s: cannot be evaluated: the window ends "
                       f"{seen_s:.2f} s after the push, less than 0.5 s after the CoM settled")
        elif settle[-1] > t_max:
            bad.append(f"push at {p['t_s']:g} s: true CoM "
                       + ("never settles" if settle[-1] == np.inf else f"settles after {settle[-1]:.2f} s")
                       + f" (bound {bound * 100:g} cm within {t_max:g} s)")
    m["com_settle_s"], m["com_max_error_m"] = settle, peak
    rep["com_settle_s_estimate"] = settle_est
    return not bad, "; ".join(bad) or None


def c_cop_margin(r, crit, m, rep):
    """The true CoP stays inside the true support polygon (hull of the corners of the soles in
    contact) by at least cop_margin_m while balancing and supported."""
    w = r.window(what="cop_margin")
    tr = r.truth
    i = r.idx()
    fz = tr["sole_force_r_w"][i, 2] + tr["sole_force_l_w"][i, 2]
    sup = w & (fz > 0.5 * tr.mass_kg * G)
    if not sup.any():
        raise Unevaluable("cop_margin: the robot is never supported (Σ f_z > mg/2) while balancing")
    corners = tr["corner_pos_w"][i].reshape(-1, 8, 3)
    contact = tr["sole_contact"][i] > 0.5
    cop = tr["cop_w"][i]
    margin = np.full(len(i), np.inf)
    for k in np.where(sup)[0]:
        pts = corners[k][contact[k][CONTACT_SOLE]][:, :2]
        margin[k] = hull_margin(hull_ccw(pts), cop[k, :2]) if len(pts) >= 3 else -np.inf
    kmin = int(np.argmin(margin))
    m["cop_margin_min_m"] = float(margin[kmin])
    m["cop_margin_min_t_s"] = float(r.tw[kmin])
    m["cop_margin_p5_m"] = float(np.percentile(margin[sup], 5))
    cop_des = r.rec["cop_des_w"][w]  # desired CoP, reported beside (the controller clamps it)
    rep["cop_des_max_abs_x_m"] = float(np.abs(cop_des[:, 0]).max())
    rep["cop_des_max_abs_y_m"] = float(np.abs(cop_des[:, 1]).max())
    if "cop_limit_m" in crit:
        rep["cop_des_limit_m"] = crit["cop_limit_m"]
    # 0.1 mm: ODE's contact points sit up to the penetration depth off the preset corners
    ok = m["cop_margin_min_m"] >= crit["cop_margin_m"] - 1e-4
    return ok, None if ok else (f"true CoP {m['cop_margin_min_m'] * 1000:.1f} mm from the support "
                                f"polygon's edge at t = {m['cop_margin_min_t_s']:.3f} s "
                                f"(bound {crit['cop_margin_m'] * 1000:g} mm)")


def _smooth(x, k):
    """Centred moving average over k samples; at the ends, over the samples there are."""
    w = np.ones(k)
    return np.convolve(x, w, mode="same") / np.convolve(np.ones_like(x), w, mode="same")


def c_fz_sum(r, crit, m, rep):
    """Σ true normal ground force = m g within fz_sum_rel whenever the robot is quasi-static
    (|CoM acceleration| < 0.03 m/s², no external force), while actuating on the ground. Both
    the acceleration and Σ f_z are 20 ms moving averages: the per-step contact forces carry a
    few N of hydraulic and solver ripple (reported as fz_sum_ripple_N) that is not a load."""
    w = r.window(modes=(MODE_GCOMP, MODE_BALANCE), what="fz_sum")
    tr = r.truth
    t = tr["t_s"]
    v = tr["com_vel_w"]
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(0.02 / dt)))
    acc = np.gradient(v, t, axis=0)
    acc = np.stack([_smooth(acc[:, j], k) for j in range(3)], axis=1)
    qs_t = (np.linalg.norm(acc, axis=1) < 0.03) & (np.linalg.norm(tr["ext_force_w"], axis=1) < 1.0)
    i = r.idx()
    qs = w & qs_t[i]
    m["quasi_static_s"] = float(qs.sum() * 1e-3)
    if qs.sum() < 100:
        raise Unevaluable(f"fz_sum: the robot is quasi-static for only {qs.sum()} ms while actuating")
    mg = tr.mass_kg * G
    fz_raw = tr["sole_force_r_w"][:, 2] + tr["sole_force_l_w"][:, 2]
    fz_avg = _smooth(fz_raw, k)
    m["fz_sum_ripple_N"] = float(np.std((fz_raw - fz_avg)[i][qs]))
    fz = fz_avg[i]
    rel = np.abs(fz[qs] - mg) / mg
    m["fz_sum_rel_median"] = float(np.median(rel))
    m["fz_sum_rel_max"] = float(rel.max())
    fz_des = r.rec["f_S_des_N"][:, :, 2].sum(axis=1)
    rel_des = np.abs(fz_des[w] + mg) / mg
    rep["fz_des_sum_rel_p95"] = float(np.percentile(rel_des, 95))
    rep["fz_des_sum_rel_max"] = float(rel_des.max())
    ok = m["fz_sum_rel_max"] <= crit["fz_sum_rel"]
    return ok, None if ok else (f"Σ true f_z off m g by {100 * m['fz_sum_rel_max']:.2f} % while "
                                f"quasi-static (bound {100 * crit['fz_sum_rel']:g} %)")


def c_cop_leads_com(r, crit, m, rep):
    pushes = r.pushes(need_after_s=1.0, what="cop_leads_com")
    r.window(what="cop_leads_com")
    tw = r.tw
    cop = r.to_sw(r.at("cop_w"))
    com = r.com_true_sw()
    leads, leads_des = [], []
    for p in pushes:
        t1 = min(p["t_s"] + 3.0, tw[-1])
        leads.append(_lead_s(tw, cop[:, 0], com[:, 0], p["t_s"], t1))
        leads_des.append(_lead_s(tw, r.rec["cop_des_w"][:, 0], r.rec["com_w"][:, 0], p["t_s"], t1))
    m["cop_leads_com_s"] = leads
    rep["cop_des_leads_com_est_s"] = leads_des
    ok = all(x > 0 for x in leads)
    return ok, None if ok else f"true CoP does not lead the true CoM (lags {leads} s)"


def c_foot_lifts_off(r, crit, m, rep):
    tr = r.truth
    t = tr["t_s"]
    pushes = r.pushes(what="foot_lifts_off")
    c = tr["sole_contact"]
    after = t >= pushes[0]["t_s"]
    lifted = after & (c.min(axis=1) == 0) & (c.max(axis=1) == 1)
    m["single_support_s"] = float(lifted.sum() * np.median(np.diff(t)))
    ok = m["single_support_s"] > 0.01
    return ok, None if ok else "no sole left the ground after the push"


def c_ends_balanced(r, crit, m, rep):
    tr = r.truth
    t = tr["t_s"]
    tail = t >= t[-1] - 0.5
    c = tr["sole_contact"]
    m["end_com_speed_m_s"] = float(np.abs(tr["com_vel_w"][tail]).max())
    down = bool(c[tail].min() == 1)
    fell = bool(tr["fallen"].max() > 0)
    ok = down and m["end_com_speed_m_s"] < 0.02 and not fell
    why = []
    if not down:
        why.append("a sole is off the ground in the last 0.5 s")
    if m["end_com_speed_m_s"] >= 0.02:
        why.append(f"CoM still moving at {m['end_com_speed_m_s']:.3f} m/s")
    if fell:
        why.append("fell")
    return ok, "; ".join(why) or None


def c_com_dev(r, crit, m, rep):
    """§IV-C (anticipation): the largest true horizontal CoM deviation from the target from the
    start of each push to 1.5 s after its end, with the GAF numbers beside it: the true ground
    reaction plus the true external force is M r̈_C (the net horizontal force on the CoM, RMS
    over the window); the desired GAF's error is the true ground reaction vs -f̄_P (reported)."""
    pushes = r.pushes(need_after_s=1.5, what="com_dev")
    r.window(what="com_dev")
    tw, des = r.tw, r.rec["com_des_w"]
    com = r.com_true_sw()
    err = np.hypot(com[:, 0] - des[:, 0], com[:, 1] - des[:, 1])
    grf = r.at("sole_force_r_w") + r.at("sole_force_l_w")
    ext = r.at("ext_force_w")
    dev, net, gaf_err = [], [], []
    for p in pushes:
        win = (tw >= p["t_s"]) & (tw <= p["t_s"] + p["duration_s"] + 1.5)
        dev.append(float(err[win].max()))
        net.append(_rms(np.linalg.norm((grf + ext)[win, :2], axis=1)))
        gaf_err.append(_rms(np.linalg.norm((grf + r.rec["f_P_des_N"])[win, :2], axis=1)))
    m["com_dev_max_m"] = dev
    m["net_horizontal_force_rms_N"] = net
    rep["gaf_true_vs_desired_rms_N"] = gaf_err
    ok = max(dev) <= crit["com_dev_max_m"]
    return ok, None if ok else (f"true CoM deviates {max(dev) * 1000:.1f} mm from the target "
                                f"(bound {crit['com_dev_max_m'] * 1000:g} mm)")


def c_arm_joints_move(r, crit, m, rep):
    """Fig. 9 ("the contact forces are distributed over the whole body, including the arms
    (the arm joints are moving)"): during the trajectory, the true arm joint angles move (the
    largest peak-to-peak over the arm joints >= arm_joints_move_rad) and the arm joints carry
    torque (true applied torque, reported per joint: its range while squatting)."""
    tr = r.truth
    t = tr["t_s"]
    trj = r.s.get("trajectories", [])
    if not trj:
        raise Unevaluable("arm_joints_move: the scenario has no trajectory")
    w = (t >= trj[0]["t_s"] + 0.5) & (t <= min(trj[0]["t_stop_s"], t[-1]))
    if w.sum() < 100:
        raise Unevaluable("arm_joints_move: the run ends before the trajectory")
    arm = list(JOINT_CLASSES["arm"])
    q = tr["q_rad"][w][:, arm]
    tau = tr["tau_Nm"][w][:, arm]
    ptp = np.ptp(q, axis=0)
    m["arm_joint_ptp_max_rad"] = float(ptp.max())
    m["arm_joint_ptp_rad"] = [float(x) for x in ptp]
    m["arm_tau_ptp_Nm"] = [float(x) for x in np.ptp(tau, axis=0)]
    m["arm_tau_abs_max_Nm"] = float(np.abs(tau).max())
    legs = tr["tau_Nm"][w][:, list(JOINT_CLASSES["leg"])]
    m["arm_share_of_tau_ptp"] = float(np.ptp(tau, axis=0).sum() /
                                      max(np.ptp(tau, axis=0).sum() + np.ptp(legs, axis=0).sum(), 1e-9))
    ok = m["arm_joint_ptp_max_rad"] >= crit["arm_joints_move_rad"]
    return ok, None if ok else (f"the arm joints move at most {m['arm_joint_ptp_max_rad']:.4f} rad "
                                f"(bound {crit['arm_joints_move_rad']:g})")


def _base_rpy(r):
    """True base (pelvis) roll, pitch and yaw at each WBC tick; yaw relative to Σ_W's heading
    (the feet's), the quantity (40) controls."""
    q = r.at("base_quat_w")
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    _, psi = r.frame()
    return roll, pitch, np.angle(np.exp(1j * (yaw - psi)))


def _motion_window(r, what):
    """Pushes: from the first push to the end; else the first trajectory (from +0.5 s)."""
    w = r.window(what=what)
    tw = r.tw
    if r.s.get("pushes"):
        p0 = r.pushes(what=what)[0]
        return w & (tw >= p0["t_s"] - 0.25), p0["t_s"]
    trj = r.s.get("trajectories", [])
    if trj:
        return w & (tw >= trj[0]["t_s"] + 0.5) & (tw <= trj[0].get("t_stop_s", 1e9)), trj[0]["t_s"]
    raise Unevaluable(f"{what}: the scenario has no push and no trajectory")


def c_yaw_held(r, crit, m, rep):
    """(40)/(41): the true base heading relative to the feet stays within yaw_dev_max_rad of
    where it was before the push / at the trajectory's start; reports its largest deviation,
    the deviation at the end, and the true yaw of the feet (a slipping support foot)."""
    w, t0 = _motion_window(r, "yaw_held")
    _, _, yaw = _base_rpy(r)
    ref = yaw[w][0] if not r.s.get("pushes") else float(np.mean(yaw[w & (r.tw < t0)]))
    dev = np.abs(yaw[w] - ref)
    _, psi = r.frame()
    m["base_yaw_dev_max_rad"] = float(dev.max())
    m["base_yaw_dev_end_rad"] = float(dev[-1])
    m["base_yaw_ptp_rad"] = float(np.ptp(yaw[w]))
    m["feet_yaw_drift_rad"] = float(np.ptp(np.unwrap(psi[w])))
    ok = m["base_yaw_dev_max_rad"] <= crit["yaw_dev_max_rad"]
    return ok, None if ok else (f"the base heading deviates {m['base_yaw_dev_max_rad']:.4f} rad "
                                f"(bound {crit['yaw_dev_max_rad']:g})")


def c_base_tilt(r, crit, m, rep):
    """(42): the true base roll/pitch (true vertical) RMS over the motion window."""
    w, _ = _motion_window(r, "base_tilt")
    roll, pitch, _ = _base_rpy(r)
    m["base_roll_rms_rad"] = _rms(roll[w])
    m["base_pitch_rms_rad"] = _rms(pitch[w])
    m["base_tilt_rms_rad"] = _rms(np.hypot(roll[w], pitch[w]))
    ok = m["base_tilt_rms_rad"] <= crit["base_tilt_rms_rad"]
    return ok, None if ok else (f"base tilt RMS {m['base_tilt_rms_rad']:.4f} rad "
                                f"(bound {crit['base_tilt_rms_rad']:g})")


def c_segment_yields_first(r, crit, m, rep):
    tr = r.truth
    t = tr["t_s"]
    p0 = r.pushes(what="segment_yields_first")[0]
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
    thr = crit.get("yield_threshold_m", 0.01)  # onset: displacement along the push passes 1 cm
    m["segment_onset_t_s"] = float(tw_[np.argmax(seg >= thr)] - p0["t_s"]) if seg.max() >= thr else float("inf")
    m["com_onset_t_s"] = float(tw_[np.argmax(comd >= thr)] - p0["t_s"]) if comd.max() >= thr else float("inf")
    ok = m["segment_onset_t_s"] < m["com_onset_t_s"] and m["segment_peak_m"] > m["com_peak_m"]
    return ok, None if ok else "the pushed point does not move before and further than the CoM"


def c_legs_stay_put(r, crit, m, rep):
    tr = r.truth
    t = tr["t_s"]
    ends = [p["t_s"] + p["duration_s"] for p in r.s.get("pushes", [])]
    ends += [h.get("t_stop_s", 0.0) for h in r.s.get("hands", [])]
    if not ends:
        raise Unevaluable("legs_stay_put: the scenario has no push or hand to move the legs")
    t_end = max(ends)
    late = t >= t_end + 1.0
    if late.sum() < 100:
        raise Unevaluable(f"legs_stay_put: the run ends {t[-1] - t_end:.2f} s after the last "
                          "hand/push, less than 1.1 s")
    dq = tr["dq_rad_s"][:, :14]
    m["leg_max_speed_after_1s_deg_s"] = float(np.degrees(np.abs(dq[late]).max()))
    q = tr["q_rad"][:, :14]
    m["leg_displacement_by_push_deg"] = float(np.degrees(np.abs(q[late][0] - q[0]).max()))
    drift = np.abs(q[late][-1] - q[late][0]) / max(t[late][-1] - t[late][0], 1e-9)
    m["leg_drift_after_1s_deg_s"] = float(np.degrees(drift.max()))
    ok = m["leg_drift_after_1s_deg_s"] < crit.get("drift_deg_s", 1.0) and m["leg_displacement_by_push_deg"] > 1.0
    return ok, None if ok else "legs drift after the hand let go, or were never moved"


def c_com_tracking(r, crit, m, rep):
    w = r.window(what="com_tracking")
    trj = r.s.get("trajectories", [])
    tw = r.tw
    if trj:
        w &= (tw >= trj[0]["t_s"] + 0.5) & (tw <= trj[0]["t_stop_s"])
    if not w.any():
        raise Unevaluable("com_tracking: no balancing tick inside the trajectory window")
    des = r.rec["com_des_w"][w]
    e = r.com_true_sw()[w] - des
    m["com_rms_error_m"] = _rms(np.linalg.norm(e, axis=1))
    m["com_rms_error_z_m"] = _rms(e[:, 2])
    rep["com_des_z_ptp_m"] = float(np.ptp(des[:, 2]))
    e_est = r.rec["com_w"][w] - des
    rep["com_rms_error_estimate_m"] = _rms(np.linalg.norm(e_est, axis=1))
    ok = m["com_rms_error_m"] <= crit["com_rms_m"]
    return ok, None if ok else f"true CoM RMS error {m['com_rms_error_m'] * 1000:.1f} mm"


def c_foot_tracks(r, crit, m, rep):
    trj = [x for x in r.s.get("trajectories", []) if x.get("kind") == "task_sine"]
    frame = trj[0]["frame"] if trj else "r_sole_center"
    slot = TASK_SLOTS[frame]
    if slot < 2:
        raise Unevaluable(f"foot_tracks: task frame {frame} is not a sole")
    w = r.rec["task_active"][:, slot] == 1
    if trj:
        w &= r.tw >= trj[0]["t_s"] + 1.0
    if not w.any():
        raise Unevaluable(f"foot_tracks: the {frame} task was never active")
    foot = r.to_sw(r.at("sole_center_w").reshape(-1, 2, 3)[:, slot - 2])
    des = r.rec["task_des_w"][:, slot]
    e = foot[w] - des[w]
    m["foot_rms_error_m"] = _rms(np.linalg.norm(e, axis=1))
    m["foot_rms_error_xyz_m"] = [_rms(e[:, k]) for k in range(3)]
    rep["foot_target_ptp_m"] = [float(x) for x in np.ptp(des[w], axis=0)]
    e_est = r.rec["task_pos_w"][w, slot] - des[w]
    rep["foot_rms_error_estimate_m"] = _rms(np.linalg.norm(e_est, axis=1))
    ok = m["foot_rms_error_m"] <= crit["foot_rms_m"]
    if "com_over_support_m" in crit:  # Σ_W origin = support-foot centre while the foot is up
        exy = np.hypot(*r.com_true_sw()[w, :2].T)
        m["com_from_support_centre_rms_m"] = _rms(exy)
        ok2 = m["com_from_support_centre_rms_m"] <= crit["com_over_support_m"]
        r_ = [] if ok else [f"true foot RMS error {m['foot_rms_error_m'] * 1000:.1f} mm"]
        if not ok2:
            r_.append(f"true CoM {m['com_from_support_centre_rms_m'] * 1000:.1f} mm RMS from the "
                      "support-foot centre")
        return ok and ok2, "; ".join(r_) or None
    return ok, None if ok else f"true foot RMS error {m['foot_rms_error_m'] * 1000:.1f} mm"


def c_torso_tracks(r, crit, m, rep):
    tr = r.truth
    t = tr["t_s"]
    js = [x for x in r.s.get("trajectories", []) if x.get("kind") == "joint_sine"]
    if not js:
        raise Unevaluable("torso_tracks: the scenario has no joint_sine trajectory")
    jt = js[0]
    j = joint_index(jt["joint"])
    q = tr["q_rad"][:, j]
    i0 = int(np.argmax(t >= jt["t_s"]))
    w = (t >= jt["t_s"] + 0.5) & (t < min(jt["t_stop_s"], t[-1]))
    if not w.any():
        raise Unevaluable("torso_tracks: the run ends before the trajectory starts")
    ref = q[i0] + jt["amplitude_rad"] * np.sin(2 * np.pi * jt["freq_hz"] * (t - jt["t_s"]))
    m["joint_traj_rms_rad"] = _rms(q[w] - ref[w])
    m["joint_traj_ptp_rad"] = float(np.ptp(q[w]))
    ok = m["joint_traj_rms_rad"] <= crit["torso_rms_rad"]
    return ok, None if ok else f"torso joint RMS error {m['joint_traj_rms_rad']:.4f} rad"


def c_arm_moves(r, crit, m, rep):
    tr = r.truth
    hp = tr["hand_point_w"]
    act_ = np.linalg.norm(tr["ext_force_w"], axis=1) > 0
    if not act_.any():
        raise Unevaluable("arm_moves: no hand force was ever applied in the run")
    m["hand_travel_m"] = float(np.ptp(hp[act_, 0]))
    m["hand_force_max_N"] = float(np.linalg.norm(tr["ext_force_w"], axis=1).max())
    ok = m["hand_travel_m"] >= crit["arm_moves_m"]
    return ok, None if ok else f"the hand travels only {m['hand_travel_m'] * 100:.1f} cm"


#: pass-block key -> (check name, function). A key present in "pass" names the criterion.
def _orient_target_E(o, t):
    """exp(sine) exp(step) of an "orient_tasks" entry at times t (n,) -> (n, 3, 3), Σ_W; the
    same composition as hil/operator/operator_script.c op_script_orient_target."""
    from scipy.spatial.transform import Rotation
    t = np.asarray(t, float)
    step = np.array(o.get("step_rad", [0.0, 0.0, 0.0]), float)
    rs = np.where((t >= o.get("step_t_s", o["t_s"]))[:, None], step[None, :], 0.0)
    ax = np.array(o.get("sine_axis", [0.0, 0.0, 1.0]), float)
    ax = ax / np.linalg.norm(ax)
    ts0, ts1 = o.get("sine_t_s", o["t_s"]), o.get("sine_t_stop_s", 1e9)
    th = np.where((t >= ts0) & (t < ts1),
                  o.get("sine_amplitude_rad", 0.0) * np.sin(2 * np.pi * o.get("sine_freq_hz", 0.0) * (t - ts0)),
                  0.0)
    return (Rotation.from_rotvec(th[:, None] * ax[None, :]) * Rotation.from_rotvec(rs)).as_matrix()


def orient_error(r, what="orient_tracks", stride=5):
    """§III-C orientation task, on truth: the true orientation error |log(R R̄^T)| (rad) of the
    first "orient_tasks" entry's link, every `stride`-th WBC tick from the task's start. R: the
    link's true orientation (Pinocchio forward kinematics of the true base pose and joint
    angles); R̄ = E(t) R(t0) with the scenario's E (operator_script.c), applied in Σ_W (the
    true feet heading at t0). Returns (t, err (n,), err_vec (n, 3) world)."""
    from scipy.spatial.transform import Rotation
    ots = r.s.get("orient_tasks", [])
    if not ots:
        raise Unevaluable(f"{what}: the scenario has no orient_tasks")
    o = ots[0]
    tw = r.tw
    sel = np.nonzero(tw >= o["t_s"])[0][::stride]
    if len(sel) < 10:
        raise Unevaluable(f"{what}: the run ends before the orientation task starts "
                          f"({o['t_s']:g} s)")
    from cbtools.hil.replay import ACTUATORS, Kin
    frames = {f["name"]: f["link"] for f in json.load(open(ACTUATORS))["frames"]}
    link = frames[o["frame"]]
    kin = Kin()
    fid = kin.model.getFrameId(link)
    idx = r.idx()[sel]
    tr = r.truth
    Rs = np.empty((len(sel), 3, 3))
    for n, i in enumerate(idx):
        kin.update(kin.config(tr["base_pos_w"][i], tr["base_quat_w"][i], tr["q_rad"][i]))
        Rs[n] = kin.data.oMf[fid].rotation
    _, psi = r.frame()
    c, s_ = np.cos(psi[sel[0]]), np.sin(psi[sel[0]])
    Rz = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]])
    E = _orient_target_E(o, tw[sel])
    Rt = Rz @ E @ Rz.T @ Rs[0]
    ev = Rotation.from_matrix(Rs @ np.transpose(Rt, (0, 2, 1))).as_rotvec()
    return tw[sel], np.linalg.norm(ev, axis=1), ev


def c_orient_tracks(r, crit, m, rep):
    """§III-C orientation task: true error RMS from 0.5 s after the task's start (orient_rms_rad)
    and, after the step, the error within orient_settle_rad from step_t_s + orient_settle_s
    until the sine starts (or the end). Peak error and the final error reported."""
    t, e, _ = orient_error(r)
    o = r.s["orient_tasks"][0]
    w = t >= o["t_s"] + 0.5
    if not w.any():
        raise Unevaluable("orient_tracks: no tick 0.5 s after the orientation task's start")
    m["orient_err_rms_rad"] = _rms(e[w])
    m["orient_err_max_rad"] = float(e[w].max())
    m["orient_err_end_rad"] = float(e[-1])
    bad = []
    if "orient_rms_rad" in crit and not m["orient_err_rms_rad"] <= crit["orient_rms_rad"]:
        bad.append(f"orientation error RMS {m['orient_err_rms_rad']:.4f} rad "
                   f"(bound {crit['orient_rms_rad']:g})")
    if "orient_settle_rad" in crit:
        ts = o.get("step_t_s", o["t_s"]) + crit.get("orient_settle_s", 1.0)
        t1 = o.get("sine_t_s", 1e9) if o.get("sine_amplitude_rad", 0.0) > 0 else 1e9
        ws = (t >= ts) & (t < t1)
        if not ws.any():
            raise Unevaluable(f"orient_tracks: the run ends before {ts:g} s (step settling)")
        m["orient_settled_max_rad"] = float(e[ws].max())
        # time after the step until the error stays within the bound
        wt = (t >= o.get("step_t_s", o["t_s"])) & (t < t1)
        out = np.nonzero(wt & (e > crit["orient_settle_rad"]))[0]
        t_last = t[out[-1]] if len(out) else o.get("step_t_s", o["t_s"])
        m["orient_settle_time_s"] = float(t_last - o.get("step_t_s", o["t_s"]))
        if not m["orient_settled_max_rad"] <= crit["orient_settle_rad"]:
            bad.append(f"orientation error {m['orient_settled_max_rad']:.4f} rad after the step "
                       f"settled (bound {crit['orient_settle_rad']:g} from {ts:g} s)")
    return not bad, "; ".join(bad) or None


CRITERIA = [
    ("no_fall", "no_fall", c_no_fall),
    ("com_settle_m", "com_settles", c_com_settles),
    ("cop_margin_m", "cop_inside_support", c_cop_margin),
    ("fz_sum_rel", "fz_sum_is_mg", c_fz_sum),
    ("cop_leads_com", "cop_leads_com", c_cop_leads_com),
    ("foot_lifts_off", "foot_lifts_off", c_foot_lifts_off),
    ("ends_balanced", "ends_balanced", c_ends_balanced),
    ("segment_yields_first", "segment_yields_first", c_segment_yields_first),
    ("com_dev_max_m", "com_dev", c_com_dev),
    ("arm_joints_move_rad", "arm_joints_move", c_arm_joints_move),
    ("yaw_dev_max_rad", "yaw_held", c_yaw_held),
    ("base_tilt_rms_rad", "base_tilt", c_base_tilt),
    ("legs_stay_put", "legs_stay_put", c_legs_stay_put),
    ("com_rms_m", "com_tracking", c_com_tracking),
    ("foot_rms_m", "foot_tracks", c_foot_tracks),
    ("torso_rms_rad", "torso_tracks", c_torso_tracks),
    ("arm_moves_m", "arm_moves", c_arm_moves),
    ("orient_rms_rad", "orient_tracks", c_orient_tracks),
]


# ---- closed-loop quality: actual vs desired, each with its bound in pass.quality -------------

def _actuating_window(r):
    hung = r.s.get("mount") == "hung"
    return r.window(modes=(MODE_GCOMP_HUNG,) if hung else (MODE_BALANCE,), what="quality")


def q_corner_fz(r, q):
    """True corner normal forces vs the desired ones (−f̄_zSj, (22)/(27)), supported ticks."""
    w = _actuating_window(r)
    des = -r.rec["f_S_des_N"][:, :, 2]
    act = r.at("corner_fz_N")
    e = (act - des)[w]
    q["corner_fz_rms_N"] = _rms(e)
    q["corner_fz_max_N"] = float(np.abs(e).max())


def q_cop(r, q):
    w = _actuating_window(r)
    cop = r.to_sw(r.at("cop_w"))[w, :2]
    e = np.linalg.norm(cop - r.rec["cop_des_w"][w, :2], axis=1)
    q["cop_err_rms_m"] = _rms(e)
    q["cop_err_max_m"] = float(e.max())


def q_tau(r, q):
    """Joint torque tracking, true applied torque vs the WBC's command (seen by the boards one
    WBC period later), RMS per joint class; joints under trajectory (position) control excluded."""
    w = _actuating_window(r)
    tau_true = r.at("tau_Nm", lag_s=1e-3)[w]
    tau_cmd = r.rec["tau_cmd_Nm"][w]
    skip = set()
    for x in r.s.get("trajectories", []):
        if x.get("kind") == "joint_sine":
            skip.add(joint_index(x["joint"]))
    out = {}
    for cls, js in JOINT_CLASSES.items():
        js = [j for j in js if j not in skip]
        out[cls] = _rms(tau_true[:, js] - tau_cmd[:, js])
    q["tau_rms_Nm"] = out


def q_com_est(r, q):
    """The WBC's CoM estimate vs the true CoM, both in Σ_W."""
    w = _actuating_window(r)
    e = r.rec["com_w"][w] - r.com_true_sw()[w]
    n = np.linalg.norm(e, axis=1)
    q["com_est_rms_m"] = _rms(n)
    q["com_est_max_m"] = float(n.max())
    q["com_est_max_xy_m"] = float(np.hypot(e[:, 0], e[:, 1]).max())
    q["com_est_max_z_m"] = float(np.abs(e[:, 2]).max())


#: quality metric -> (function that computes it, bounds it produces)
QUALITY = [(q_corner_fz, ("corner_fz_rms_N", "corner_fz_max_N")),
           (q_cop, ("cop_err_rms_m", "cop_err_max_m")),
           (q_tau, ("tau_rms_Nm",)),
           (q_com_est, ("com_est_rms_m", "com_est_max_m"))]


def _check_quality(bounds, q, ck, reasons, errors):
    for key, bound in bounds.items():
        name = f"quality.{key}"
        if key in errors:
            ck[name], reasons[name] = False, errors[key]
            continue
        if key not in q:
            ck[name], reasons[name] = False, f"unknown quality metric '{key}'"
            continue
        v = q[key]
        if isinstance(bound, dict):
            bad = [f"{c} {v.get(c, float('nan')):.1f} N m > {b:g}" for c, b in bound.items()
                   if not (v.get(c, float("nan")) <= b)]
            ck[name] = not bad
            if bad:
                reasons[name] = "torque tracking RMS: " + ", ".join(bad)
        else:
            ck[name] = bool(v <= bound)
            if not ck[name]:
                reasons[name] = f"{key} = {v:.4g} > bound {bound:g}"


def evaluate(s, run_dir, short=False):
    """Judge one run. Returns {pass, checks, reasons, metrics (truth), quality (actual vs
    desired), reported (the controller's own numbers)}."""
    crit = s.get("pass", {})
    r = Run(s, run_dir, short)
    out = {"metrics": {}, "reported": {}, "quality": {}, "checks": {}, "reasons": {}}
    m, rep, q, ck, why = out["metrics"], out["reported"], out["quality"], out["checks"], out["reasons"]
    try:
        m["sim_time_s"] = r.t_end
    except Unevaluable as e:  # nothing can be judged without the truth
        out["pass"], out["error"] = False, str(e)
        ck["truth"], why["truth"] = False, str(e)
        return out
    try:
        m["wbc_cycles"] = int(len(r.rec.t_us))
    except Unevaluable as e:
        m["wbc_cycles"] = 0
        out["wbc_record"] = str(e)
    lcm_wbc = load_wbc(run_dir)
    out["lcm_wbc_messages"] = int(len(lcm_wbc.t_us)) if lcm_wbc is not None else 0
    named = [(key, name, fn) for key, name, fn in CRITERIA
             if crit.get(key, key == "no_fall") is not False and crit.get(key, True) is not None]
    for key, name, fn in named:
        try:
            ok, reason = fn(r, crit, m, rep)
        except Unevaluable as e:
            ok, reason = False, f"cannot be evaluated: {e}"
        ck[name] = bool(ok)
        if reason:
            why[name] = reason
    errors = {}
    for fn, keys in QUALITY:
        try:
            fn(r, q)
        except Unevaluable as e:
            for k in keys:
                errors[k] = f"cannot be evaluated: {e}"
    _check_quality(crit.get("quality", {}), q, ck, why, errors)
    if not ck:
        ck["criteria"], why["criteria"] = False, "the scenario names no pass criterion"
    out["pass"] = all(ck.values())
    return out


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items()) + "}"
    return str(v)


def format_summary(r):
    lines = [f"hil: {r['scenario']} ({r['paper']}): {'PASS' if r.get('pass') else 'FAIL'}"
             "  (judged on the emulator's truth)"]
    why = r.get("reasons", {})
    for k, v in sorted(r.get("checks", {}).items()):
        lines.append(f"  {'ok  ' if v else 'FAIL'} {k}" + (f": {why[k]}" if k in why and not v else ""))
    for title, key in (("truth", "metrics"), ("actual vs desired", "quality"),
                       ("controller's own numbers (reported, not judged)", "reported")):
        if r.get(key):
            lines.append(f"  {title}:")
            for k, v in sorted(r[key].items()):
                lines.append(f"       {k} = {_fmt(v)}")
    for k in ("rtf", "wall_s"):
        if k in r:
            lines.append(f"       {k} = {r[k]:.3g}")
    for b, v in r.get("bus_load", {}).items():
        lines.append(f"       CAN {b}: {v['frames']} frames, load {100 * v['load_worst']:.1f} % "
                     f"(worst-case stuffing)")
    return "\n".join(lines)
