#!/usr/bin/env python3
"""Issue 14: the compliant WBC against the position-based baseline, same robot, same pushes.

    tools/hil/compare.py SCENARIO [--short]     # both controllers back to back, one figure
    tools/hil/compare.py --all [--short] [--no-impulse] [--doc docs/comparison.md]

A compare scenario (hil/scenarios/compare_*.json, key "compare": {"kind": ...}) is run twice
by tools/hil/run.py, `--controller compliant` then `--controller position`, into
runs/<ts>-<name>/{compliant,position}/; this script then reads both truth.bin files (the
emulator's ground truth; never a controller's own numbers), writes compare.json and
compare.png (both controllers in each panel) in runs/<ts>-<name>/.

--all runs the five experiments (three pushes, uneven ground, the held arm, standing; the
survivable impulse by bisection through tools/hil/campaign.py with the scenario override
"controller") and rewrites the generated part of docs/comparison.md (table + figures in
docs/comparison/).
"""
import argparse
import datetime
import json
import os
import shutil
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))

from cbtools.hil import metrics
from cbtools.hil import scenario as scen

CONTROLLERS = ("compliant", "position")
LABEL = {"compliant": "compliant (paper)", "position": "position-based (baseline)"}
COLOR = {"compliant": "tab:blue", "position": "tab:red"}
EXPERIMENTS = ("compare_push_waist", "compare_push_chest", "compare_push_knee", "compare_uneven",
               "compare_arm", "compare_stand")
LEG = slice(0, 14)
MOVE_M = 0.01  # "moves": 1 cm along the push from its position just before the push


# ---- running ---------------------------------------------------------------------------------

def run_pair(name, short=False, out=None, quiet=False):
    """Both controllers on scenario `name`, back to back. Returns the pair's folder."""
    s = scen.load(name)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = out or os.path.join(ROOT, "runs", f"{stamp}-{s['name']}")
    os.makedirs(out, exist_ok=True)
    for ctl in CONTROLLERS:
        rd = os.path.join(out, ctl)
        cmd = ["nice", "-n", "10", sys.executable, os.path.join(HERE, "run.py"), "--scenario", name,
               "--controller", ctl, "--run-dir", rd, "--no-plots", "--lean"]
        if short:
            cmd.append("--short")
        print(f"compare: {s['name']}: {LABEL[ctl]} ...", flush=True)
        r = subprocess.run(cmd, capture_output=True, text=True)
        with open(os.path.join(out, f"{ctl}.out"), "w") as f:
            f.write(r.stdout + r.stderr)
        if r.returncode not in (0, 1):  # 1 = criteria failed (a fall is a result here)
            raise RuntimeError(f"{name} ({ctl}): run.py exit {r.returncode}; see {out}/{ctl}.out")
        if not quiet:
            line = [x for x in r.stdout.splitlines() if "judged on the emulator" in x]
            print("  " + (line[0] if line else "(no verdict)"), flush=True)
    res = evaluate_pair(s, out)
    with open(os.path.join(out, "compare.json"), "w") as f:
        json.dump(res, f, indent=1, sort_keys=True)
    figure(s, out, res)
    print(f"compare: {s['name']}: {os.path.relpath(out, ROOT)}/compare.png")
    return out


# ---- truth metrics ---------------------------------------------------------------------------

class R:
    """One run's truth, in the support frame: origin between the true sole centres at the
    start of the push (or of the run), world axes."""

    def __init__(self, run_dir):
        self.T = metrics.Truth(run_dir)
        self.t = self.T["t_s"]
        self.dt = float(np.median(np.diff(self.t)))
        mid = self.T["sole_center_w"].reshape(-1, 2, 3).mean(axis=1)
        self.mid0 = mid[np.searchsorted(self.t, 0.5)]
        self.fallen = bool(self.T["fallen"].max() > 0)
        self.fall_t = float(self.t[np.argmax(self.T["fallen"] > 0)]) if self.fallen else None

    def i(self, t):
        return int(np.clip(np.searchsorted(self.t, t), 0, len(self.t) - 1))

    def col(self, k):
        return self.T[k]


def _first_cross(t, x, thr, t0):
    m = (t >= t0) & (x >= thr)
    return float(t[np.argmax(m)]) if m.any() else None


def _settle(t, e, tol, t0):
    """First time after t0 from which |e| stays below tol to the end (None if never)."""
    m = t >= t0
    tt, ee = t[m], np.abs(e[m])
    bad = np.nonzero(ee >= tol)[0]
    if len(bad) == 0:
        return float(tt[0])
    if bad[-1] == len(tt) - 1:
        return None
    return float(tt[bad[-1] + 1])


def effort(r, t0, t1):
    """Joint torque RMS (all joints, legs) and mean hydraulic supply power in [t0, t1)."""
    m = (r.t >= t0) & (r.t < t1)
    tau = r.col("tau_Nm")[m]
    out = {"tau_rms_all_Nm": float(np.sqrt(np.mean(tau ** 2))),
           "tau_rms_leg_Nm": float(np.sqrt(np.mean(tau[:, LEG] ** 2))),
           "tau_max_leg_Nm": float(np.abs(tau[:, LEG]).max())}
    if "hyd_power_W" in r.T:
        out["hyd_power_mean_W"] = float(np.mean(r.col("hyd_power_W")[m]))
    return out


def push_metrics(s, r):
    h = s["hands"][0]
    t0, t1 = h["t_s"], h["t_stop_s"]
    u = np.array(h["amplitude_m"]) / np.linalg.norm(h["amplitude_m"])  # the push direction
    f = r.col("hand_force_w")
    fu = f @ u
    m = (r.t >= t0) & (r.t < t1)
    i0 = r.i(t0 - 0.005)
    pts = {"pushed point": r.col("hand_point_w"), "pelvis": r.col("base_pos_w"),
           "CoM": r.col("com_w")}
    first = {}
    for k, p in pts.items():
        d = (p - p[i0]) @ u
        first[k] = _first_cross(r.t, d, MOVE_M, t0)
    com = r.col("com_w")
    dcom = (com - com[i0]) @ u
    # settling: back within 1 cm of the target both controllers use, the true support centre
    mid = r.col("sole_center_w").reshape(-1, 2, 3).mean(axis=1)
    horiz = np.linalg.norm((com - mid)[:, :2], axis=1)
    seen = {k: v for k, v in first.items() if v is not None}
    dp = (pts["pushed point"] - pts["pushed point"][i0]) @ u
    out = {
        "peak_force_N": float(fu[m].max()),
        "impulse_N_s": float(np.sum(fu[m]) * r.dt),
        "t_peak_s": float(r.t[m][np.argmax(fu[m])] - t0),
        "force_at_100ms_N": float(fu[r.i(t0 + 0.1)]),
        "force_at_200ms_N": float(fu[r.i(t0 + 0.2)]),
        "pushed_point_max_m": float(dp[r.t >= t0].max()),
        "pushed_point_back_m": float(max(0.0, -dp[r.t >= t0].min())),
        "t_move_1cm_s": {k: (None if v is None else round(v - t0, 4)) for k, v in first.items()},
        "first_to_move": min(seen, key=seen.get) if seen else "none moved 1 cm",
        "com_excursion_m": float(np.abs(dcom[r.t >= t0]).max()),
        "com_settle_s": _settle(r.t, horiz, 0.01, t1),
        "com_offset_end_m": float(horiz[-1]),
        "fallen": r.fallen,
    }
    if out["com_settle_s"] is not None:
        out["com_settle_s"] = round(out["com_settle_s"] - t1, 3)
    out["effort_push"] = effort(r, t0 - 0.5, t1 + 1.5)
    out["effort_run"] = effort(r, 1.0, r.t[-1])
    return out


def uneven_metrics(s, r):
    # the last 2 s standing: before the end, or before a fall (then the fall time is reported)
    t1 = r.fall_t - 0.3 if r.fallen else r.t[-1]
    t0 = max(1.0, t1 - 2.0)
    m = (r.t >= t0) & (r.t < t1)
    fr, fl = r.col("sole_force_r_w")[m, 2], r.col("sole_force_l_w")[m, 2]
    cz = r.col("corner_fz_N")[m]
    mg = r.T.mass_kg * 9.81
    tau = r.col("tau_Nm")[m]
    out = {"fz_right_N": float(fr.mean()), "fz_left_N": float(fl.mean()),
           "fz_left_share": float(fl.mean() / (fr.mean() + fl.mean())),
           "corners_loaded": int((cz.mean(axis=0) > 0.02 * mg / 8).sum()),
           "corner_fz_N": [round(float(x), 1) for x in cz.mean(axis=0)],
           "tau_mean_leg_Nm": [round(float(x), 1) for x in tau[:, LEG].mean(axis=0)],
           "fallen": r.fallen, "fall_t_s": r.fall_t, "window_s": [round(t0, 3), round(t1, 3)]}
    out.update(effort(r, t0, t1))
    return out


def arm_metrics(s, r):
    h = s["hands"][0]
    t0 = h["t_s"]
    u = np.array(h["velocity_m_s"]) / np.linalg.norm(h["velocity_m_s"])
    p = r.col("hand_point_w")
    i0 = r.i(t0 - 0.005)
    d = (p - p[i0]) @ u
    f = r.col("hand_force_w") @ u
    m = (r.t >= t0) & (r.t < h["t_stop_s"])
    t10 = _first_cross(r.t, d, 0.10, t0)
    out = {"max_disp_m": float(d[m].max()), "max_force_N": float(f[m].max()),
           "force_at_10cm_N": None if t10 is None else float(f[r.i(t10)]),
           "t_10cm_s": None if t10 is None else round(t10 - t0, 3), "fallen": r.fallen}
    # the force-displacement slope up to 10 cm (or the largest displacement): hand stiffness
    sel = m & (d > 0.005) & (d <= 0.10)
    if sel.sum() > 10:
        out["hand_stiffness_N_m"] = float(np.polyfit(d[sel], f[sel], 1)[0])
    out["effort_run"] = effort(r, 1.0, r.t[-1])
    return out


def stand_metrics(s, r):
    out = effort(r, 2.0, r.t[-1])  # BALANCE from 0.5 s; the CoM target reached by 2 s
    com = r.col("com_w")
    m = r.t >= r.t[-1] - 2.0  # the last 2 s: both have reached their CoM target
    out["com_sway_m"] = float(np.ptp(com[m, 0]))
    out["fallen"] = r.fallen
    return out


KINDS = {"push": push_metrics, "uneven": uneven_metrics, "arm": arm_metrics, "stand": stand_metrics}


def evaluate_pair(s, out):
    kind = s["compare"]["kind"]
    res = {"scenario": s["name"], "kind": kind, "short": None}
    for ctl in CONTROLLERS:
        rd = os.path.join(out, ctl)
        try:
            res[ctl] = KINDS[kind](s, R(rd))
        except metrics.Unevaluable as e:
            res[ctl] = {"error": str(e)}
        try:
            with open(os.path.join(rd, "summary.json")) as f:
                sm = json.load(f)
            res[ctl]["verdict_pass"] = bool(sm.get("pass"))
            res["short"] = sm.get("short")
        except OSError:
            pass
    return res


# ---- figure ----------------------------------------------------------------------------------

def figure(s, out, res, path=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kind = s["compare"]["kind"]
    fig, ax = plt.subplots(2, 2, figsize=(11, 7))
    ax = ax.ravel()
    for ctl in CONTROLLERS:
        rd = os.path.join(out, ctl)
        try:
            r = R(rd)
        except metrics.Unevaluable:
            continue
        c, lab = COLOR[ctl], LABEL[ctl]
        t = r.t
        if kind in ("push", "arm"):
            h = s["hands"][0]
            v = np.array(h["amplitude_m"] if kind == "push" else h["velocity_m_s"])
            u = v / np.linalg.norm(v)
            i0 = r.i(h["t_s"] - 0.005)
            ax[0].plot(t, r.col("hand_force_w") @ u, c, label=lab)
            ax[0].set_ylabel("pusher's contact force along the push (N)")
            ax[1].plot(t, 100 * (r.col("hand_point_w") - r.col("hand_point_w")[i0]) @ u, c,
                       label=lab + ": pushed point")
            ax[1].plot(t, 100 * (r.col("com_w") - r.col("com_w")[i0]) @ u, c, ls="--",
                       label=lab + ": CoM")
            ax[1].plot(t, 100 * (r.col("base_pos_w") - r.col("base_pos_w")[i0]) @ u, c, ls=":",
                       label=lab + ": pelvis")
            ax[1].set_ylabel("displacement along the push (cm)")
            if kind == "arm":
                d = (r.col("hand_point_w") - r.col("hand_point_w")[i0]) @ u
                m = t >= h["t_s"]
                ax[3].plot(100 * d[m], (r.col("hand_force_w") @ u)[m], c, label=lab)
                ax[3].axvline(10, color="k", lw=0.8)
                ax[3].set_xlabel("hand displacement (cm)")
                ax[3].set_ylabel("force (N)")
        if kind == "uneven":
            ax[0].plot(t, r.col("sole_force_r_w")[:, 2], c, label=lab + ": right")
            ax[0].plot(t, r.col("sole_force_l_w")[:, 2], c, ls="--", label=lab + ": left (block)")
            ax[0].set_ylabel("true normal force per sole (N)")
            tau = r.col("tau_Nm")
            ax[1].plot(t, np.sqrt(np.mean(tau[:, LEG] ** 2, axis=1)), c, label=lab)
            ax[1].set_ylabel("leg joint torque RMS over joints (N m)")
        if kind == "stand":
            tau = r.col("tau_Nm")
            ax[0].plot(t, np.sqrt(np.mean(tau[:, LEG] ** 2, axis=1)), c, label=lab)
            ax[0].set_ylabel("leg joint torque RMS over joints (N m)")
            ax[1].plot(t, 100 * (r.col("com_w")[:, 0] - r.mid0[0]), c, label=lab)
            ax[1].set_ylabel("true CoM x (cm)")
        cop = r.col("cop_w")
        ax[2].plot(t, 100 * (cop[:, 0] - r.mid0[0]), c, lw=0.8, label=lab + ": CoP x")
        ax[2].set_ylabel("true CoP x from the support centre (cm)")
        if kind != "arm" and "hyd_power_W" in r.T:
            ax[3].plot(t, r.col("hyd_power_W") / 1000.0, c, label=lab)
            ax[3].set_ylabel("hydraulic supply power (kW)")
        if r.fallen:
            for a in ax[:3]:
                a.axvline(r.fall_t, color=c, lw=2, alpha=0.4)
    for a in ax:
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="best")
    for a in ax[:3]:
        a.set_xlabel("t (s)")
    fig.suptitle(f"{s['name']}: compliant vs position-based, emulator truth")
    fig.tight_layout()
    path = path or os.path.join(out, "compare.png")
    fig.savefig(path, dpi=70)
    plt.close(fig)
    return path


# ---- survivable impulse (bisection with the campaign engine) ---------------------------------

IMPULSE_CAMPAIGN = "hil/campaigns/compare_impulse.yaml"


def impulse_campaign(out, workers=2):
    """The bisection of hil/campaigns/compare_impulse.yaml once per controller (override
    "controller"). Returns {controller: {direction_deg: (lo, hi)}}."""
    import yaml
    with open(os.path.join(ROOT, IMPULSE_CAMPAIGN)) as f:
        base = yaml.safe_load(f)
    res = {}
    for ctl in CONTROLLERS:
        c = dict(base)
        c["name"] = f"{base['name']}_{ctl}"
        c["overrides"] = {"controller": ctl}
        path = os.path.join(out, f"{c['name']}.yaml")
        with open(path, "w") as f:
            yaml.safe_dump(c, f)
        cout = os.path.join(out, c["name"])
        print(f"compare: survivable impulse, {LABEL[ctl]} (bisection, {cout})", flush=True)
        r = subprocess.run(["nice", "-n", "10", sys.executable, os.path.join(HERE, "campaign.py"),
                            path, "--out", cout, "--workers", str(workers)],
                           capture_output=True, text=True)
        with open(os.path.join(out, f"{c['name']}.out"), "w") as f:
            f.write(r.stdout + r.stderr)
        res[ctl] = brackets(cout)
    return res


def brackets(cout):
    """(largest survived, smallest failed) impulse per direction from a fragility results.csv."""
    import csv
    out = {}
    with open(os.path.join(cout, "results.csv")) as f:
        for row in csv.DictReader(f):
            d = float(row["direction_deg"])
            lo, hi = out.get(d, (0.0, None))
            imp = float(row["impulse_N_s"])
            if row["survived"] in ("True", "true", "1"):
                lo = max(lo, imp)
            else:
                hi = imp if hi is None else min(hi, imp)
            out[d] = (lo, hi)
    return out


# ---- docs/comparison.md ----------------------------------------------------------------------

BEGIN, END = "<!-- BEGIN compare.py table -->", "<!-- END compare.py table -->"


def _f(v, fmt="{:.1f}"):
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return fmt.format(v)


def table(res, imp):
    rows = []

    def row(r, name, key, fmt="{:.1f}", sub=None):
        cells = []
        for ctl in CONTROLLERS:
            d = r.get(ctl, {})
            if sub:
                d = d.get(sub, {})
            v = d.get(key)
            cells.append(v if isinstance(v, str) else _f(v, fmt))
        rows.append(f"| {name} | {cells[0]} | {cells[1]} |")

    for exp, title in (("compare_push_waist", "waist"), ("compare_push_chest", "chest"),
                       ("compare_push_knee", "knee")):
        r = res.get(exp)
        if not r:
            continue
        row(r, f"1. push {title}: pusher's peak force (N)", "peak_force_N", "{:.0f}")
        row(r, f"1. push {title}: impulse felt by the pusher (N s)", "impulse_N_s", "{:.1f}")
        row(r, f"1. push {title}: time of the peak after contact (s)", "t_peak_s", "{:.2f}")
        row(r, f"1. push {title}: pusher's force 0.1 s / 0.2 s after contact (N)",
            "force_at_100ms_N", "{:.0f}")
        rows[-1] = (f"| 1. push {title}: pusher's force 0.1 s / 0.2 s after contact (N) | " +
                    " | ".join(f"{_f(r[c].get('force_at_100ms_N'), '{:.0f}')} / "
                               f"{_f(r[c].get('force_at_200ms_N'), '{:.0f}')}"
                               for c in CONTROLLERS) + " |")
        row(r, f"1. push {title}: pushed point yields, at most (cm)", "pushed_point_max_m",
            "{:.1f}")
        row(r, f"1. push {title}: pushed point driven back against the pusher (cm)",
            "pushed_point_back_m", "{:.1f}")
        row(r, f"1. push {title}: first to move 1 cm", "first_to_move")
        for seg in ("pushed point", "pelvis", "CoM"):
            cells = [_f(r.get(c, {}).get("t_move_1cm_s", {}).get(seg), "{:.3f}")
                     for c in CONTROLLERS]
            rows.append(f"| 1. push {title}: {seg} moved 1 cm, after contact (s) | {cells[0]} | "
                        f"{cells[1]} |")
        row(r, f"1. push {title}: CoM excursion along the push (cm)", "com_excursion_m", "{:.2f}")
        row(r, f"1. push {title}: CoM back within 1 cm, after the hand left (s)", "com_settle_s",
            "{:.2f}")
        row(r, f"1. push {title}: fell", "fallen")
        row(r, f"5. push {title}: leg torque RMS, push -0.5 s .. +1.5 s (N m)", "tau_rms_leg_Nm",
            "{:.1f}", sub="effort_push")
        row(r, f"5. push {title}: hydraulic supply power, same window, mean (W)",
            "hyd_power_mean_W", "{:.0f}", sub="effort_push")
    for d, name in ((180.0, "backward"), (0.0, "forward"), (90.0, "sideways (left)")):
        cells = []
        for ctl in CONTROLLERS:
            b = imp.get(ctl, {}).get(d) if imp else None
            cells.append("not run" if b is None else
                         f"{b[0]:.0f} (falls at {'—' if b[1] is None else format(b[1], '.0f')})")
        rows.append(f"| 2. survivable chest impulse, {name} (N s) | {cells[0]} | {cells[1]} |")
    r = res.get("compare_uneven")
    if r:
        rows.append("| 3. uneven: window of the numbers below (s) | " + " | ".join(
            "{:.1f}–{:.1f}".format(*r[c]["window_s"]) if "window_s" in r[c] else "—"
            for c in CONTROLLERS) + " |")
        rows.append("| 3. uneven: normal force right / left (block) sole (N) | " + " | ".join(
            f"{_f(r[c].get('fz_right_N'), '{:.0f}')} / {_f(r[c].get('fz_left_N'), '{:.0f}')}"
            for c in CONTROLLERS) + " |")
        row(r, "3. uneven: sole corners carrying > 2 % of m g / 8 (of 8)", "corners_loaded",
            "{:d}")
        row(r, "3. uneven: leg torque RMS (N m)", "tau_rms_leg_Nm")
        row(r, "3. uneven: largest leg torque (N m)", "tau_max_leg_Nm", "{:.0f}")
        row(r, "3. uneven: fell (time, s)", "fall_t_s", "{:.2f}")
    r = res.get("compare_arm")
    if r:
        row(r, "4. held arm: force when the hand has moved 10 cm (N)", "force_at_10cm_N", "{:.0f}")
        row(r, "4. held arm: largest hand displacement (cm)", "max_disp_m", "{:.1f}")
        row(r, "4. held arm: largest force (N)", "max_force_N", "{:.0f}")
        row(r, "4. held arm: hand stiffness, slope up to 10 cm (N/m)", "hand_stiffness_N_m",
            "{:.0f}")
        row(r, "4. held arm: fell", "fallen")
    r = res.get("compare_stand")
    if r:
        row(r, "5. standing: joint torque RMS, all joints (N m)", "tau_rms_all_Nm")
        row(r, "5. standing: leg joint torque RMS (N m)", "tau_rms_leg_Nm")
        row(r, "5. standing: hydraulic supply power, mean (W)", "hyd_power_mean_W", "{:.0f}")
        row(r, "5. standing: true CoM sway x, peak to peak, last 2 s (mm)", "com_sway_m",
            "{:.2f}")
    hdr = "| experiment (truth) | compliant (paper) | position-based (baseline) |\n|---|---|---|"
    return hdr + "\n" + "\n".join(rows)


def _units(res):
    """CoM excursion and hand displacement in cm, sway in mm, for the table."""
    for r in res.values():
        for ctl in CONTROLLERS:
            d = r.get(ctl, {})
            for k, f in (("com_excursion_m", 100.0), ("max_disp_m", 100.0), ("com_sway_m", 1000.0),
                         ("pushed_point_max_m", 100.0), ("pushed_point_back_m", 100.0)):
                if d.get(k) is not None:
                    d[k] = f * d[k]


def write_doc(doc, res, imp, figs, cmdline):
    res = json.loads(json.dumps(res))
    _units(res)
    body = [BEGIN, "", f"Generated by `{cmdline}` on "
            f"{datetime.datetime.now().strftime('%Y-%m-%d %H:%M')} UTC from the emulator's truth "
            f"({'short' if any(r.get('short') for r in res.values()) else 'full'} runs).", "",
            table(res, imp), ""]
    for name, rel in figs:
        body.append(f"![{name}]({rel})")
        body.append("")
    body.append(END)
    text = open(doc).read() if os.path.exists(doc) else "# Comparison\n\n" + BEGIN + "\n" + END + "\n"
    a, b = text.find(BEGIN), text.find(END)
    if a < 0 or b < 0:
        text = text + "\n" + "\n".join(body) + "\n"
    else:
        text = text[:a] + "\n".join(body) + text[b + len(END):]
    with open(doc, "w") as f:
        f.write(text)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("scenario", nargs="?")
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--short", action="store_true")
    ap.add_argument("--no-impulse", action="store_true", help="--all without the bisection")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--doc", default=os.path.join(ROOT, "docs", "comparison.md"))
    ap.add_argument("--reuse", help="--all: a folder of an earlier --all to re-tabulate")
    args = ap.parse_args(argv)
    if not args.all:
        if not args.scenario:
            ap.error("give a compare scenario or --all")
        run_pair(args.scenario, short=args.short)
        return 0
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = args.reuse or os.path.join(ROOT, "runs", f"compare-{stamp}")
    os.makedirs(out, exist_ok=True)
    res, figs = {}, []
    figdir = os.path.join(os.path.dirname(args.doc), "comparison")
    os.makedirs(figdir, exist_ok=True)
    for name in EXPERIMENTS:
        pdir = os.path.join(out, name)
        if not (args.reuse and os.path.isdir(os.path.join(pdir, "position"))):
            run_pair(name, short=args.short, out=pdir)
        else:  # re-evaluate the kept runs (metrics or figure code changed)
            s = scen.load(name)
            r = evaluate_pair(s, pdir)
            with open(os.path.join(pdir, "compare.json"), "w") as f:
                json.dump(r, f, indent=1, sort_keys=True)
            figure(s, pdir, r)
        with open(os.path.join(pdir, "compare.json")) as f:
            res[name] = json.load(f)
        dst = os.path.join(figdir, f"{name}.png")
        shutil.copy(os.path.join(pdir, "compare.png"), dst)
        figs.append((name, os.path.relpath(dst, os.path.dirname(args.doc))))
    imp = {}
    if not args.no_impulse:
        ipath = os.path.join(out, "impulse.json")
        if args.reuse and os.path.exists(ipath):
            imp = {c: {float(k): v for k, v in d.items()} for c, d in json.load(open(ipath)).items()}
        else:
            imp = impulse_campaign(out, args.workers)
            with open(ipath, "w") as f:
                json.dump(imp, f, indent=1)
    cmd = "make compare" + (" SHORT=1" if args.short else "")
    write_doc(args.doc, res, imp, figs, cmd)
    with open(os.path.join(out, "all.json"), "w") as f:
        json.dump({"experiments": res, "impulse": {c: {str(k): v for k, v in d.items()}
                                                   for c, d in imp.items()}}, f, indent=1)
    print(f"compare: {os.path.relpath(args.doc, ROOT)} updated from {os.path.relpath(out, ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
