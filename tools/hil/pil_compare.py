"""Host WBC versus the WBC image in the loop (docs/mcu.md "Processor in the loop"): the same
scenario run twice, once with cb_wbc_fw computing the WBC on the host and once with the
bare-metal M7 image in QEMU (`run.py --pil m7`). Both runs are lockstep and deterministic, so
every difference comes from the WBC's arithmetic on the two targets.

    .venv/bin/python tools/hil/pil_compare.py HOST_RUN_DIR PIL_RUN_DIR [--json OUT]

Reads each run's truth.bin (the emulator's ground truth: CoM, CoP), its flight recorder
wbc.rec (the controller's torques per tick, in lockstep order) and summary.json (verdict,
settle times). Prints: the first tick at which the commanded torques differ and by how much,
the growth of the torque and truth differences per second of simulated time, the largest
CoM and CoP differences, and both verdicts with their settle times.
"""
import argparse
import json
import os
import sys

import numpy as np


def _truth(d):
    from cbtools.hil import metrics
    tr = metrics.Truth(d)
    return {k: tr[k] for k in ("t_s", "com_w", "cop_w", "fallen")}


def _torques(d):
    from cbtools.hil import records
    msgs = records.messages(d, strict=False)
    t = np.array([m.t_us for m in msgs], dtype=np.int64)
    tau = np.array([m.tau_cmd_Nm for m in msgs], dtype=np.float64)
    return t, tau


def _summary(d):
    with open(os.path.join(d, "summary.json")) as f:
        return json.load(f)


def _per_second(t, err):
    """max of err in each second of simulated time -> [(second, max)]."""
    out = []
    for s in range(int(np.floor(t[-1])) + 1):
        m = (t >= s) & (t < s + 1)
        if m.any():
            out.append((s, float(err[m].max())))
    return out


def compare(host, pil):
    A, B = _truth(host), _truth(pil)
    n = min(len(A["t_s"]), len(B["t_s"]))
    t = A["t_s"][:n]
    if not np.array_equal(t, B["t_s"][:n]):
        raise SystemExit("pil_compare: the two truths do not share their time stamps")
    dcom = np.linalg.norm(A["com_w"][:n] - B["com_w"][:n], axis=1)
    dcop = np.linalg.norm(A["cop_w"][:n, :2] - B["cop_w"][:n, :2], axis=1)
    ta, tau_a = _torques(host)
    tb, tau_b = _torques(pil)
    m = min(len(ta), len(tb))
    if not np.array_equal(ta[:m], tb[:m]):
        raise SystemExit("pil_compare: the two flight recorders do not share their ticks")
    dtau = np.abs(tau_a[:m] - tau_b[:m]).max(axis=1)
    scale = np.maximum(np.abs(tau_a[:m]).max(axis=1), 1e-300)
    diff = np.nonzero(dtau > 0)[0]
    # what reaches the boards is float32 (cb_can_joint_cmd_t.tau_des_Nm): the torques whose
    # float32 differ, and how close the double difference comes to one float32 ulp
    fa, fb = tau_a[:m].astype(np.float32), tau_b[:m].astype(np.float32)
    big = np.abs(tau_a[:m]) >= 1e-3  # near 0 float32 resolves any difference: counted apart
    f32_flips = int(np.count_nonzero((fa != fb) & big))
    f32_flips_small = int(np.count_nonzero((fa != fb) & ~big))
    ulp = np.spacing(np.abs(fa)).astype(np.float64)
    ratio = np.where(big, np.abs(tau_a[:m] - tau_b[:m]) / np.maximum(ulp, 1e-45), 0.0)
    first = int(diff[0]) if len(diff) else None
    sa, sb = _summary(host), _summary(pil)

    def crit(s):
        m = s.get("metrics", {})
        keep = ("com_settle_s", "com_max_error_m", "cop_margin_min_m", "cop_leads_com_s",
                "fallen")
        out = {"pass": s.get("pass"), "failed": [k for k, v in s.get("checks", {}).items() if not v]}
        out.update({k: m[k] for k in keep if k in m})
        return out

    res = {
        "host": host, "pil": pil, "truth_samples": int(n), "wbc_ticks": int(m),
        "first_tau_diff": None if first is None else {
            "tick": first, "t_s": ta[first] * 1e-6, "abs_Nm": float(dtau[first]),
            "rel": float(dtau[first] / scale[first])},
        "tau_bitwise_ticks": int(m - len(diff)),
        "tau_f32_differ": f32_flips, "tau_f32_differ_below_1mNm": f32_flips_small,
        "tau_values": int(tau_a[:m].size),
        "tau_diff_over_f32_ulp_max": float(ratio.max()),
        # a float32 flips when the double lands within |d tau| of a rounding midpoint: the
        # expected number of flips over the run is about the sum of |d tau| / ulp
        "tau_f32_flips_expected": float(ratio.sum()),
        "tau_diff_over_f32_ulp_median": float(np.median(ratio[ratio > 0])) if (ratio > 0).any()
        else 0.0,
        "tau_absdiff_max_Nm_per_s": _per_second(ta[:m] * 1e-6, dtau),
        "com_diff_max_m_per_s": _per_second(t, dcom),
        "cop_diff_max_m_per_s": _per_second(t, dcop),
        "com_diff_max_m": float(dcom.max()), "cop_diff_max_m": float(dcop.max()),
        "truth_bitwise_samples": int(np.sum((dcom == 0) & (dcop == 0))),
        "host_verdict": crit(sa), "pil_verdict": crit(sb),
    }
    return res


def format_text(r):
    lines = [f"host {r['host']}  vs  PIL {r['pil']}: {r['wbc_ticks']} WBC ticks, "
             f"{r['truth_samples']} truth samples"]
    f = r["first_tau_diff"]
    if f is None:
        lines.append("commanded torques: bitwise identical on every tick")
    else:
        lines.append(f"commanded torques: first difference at tick {f['tick']} (t={f['t_s']:.3f} s): "
                     f"{f['abs_Nm']:.3g} N m ({f['rel']:.2g} of the largest torque); "
                     f"{r['tau_bitwise_ticks']} ticks bitwise")
    lines.append(f"as float32 (the CAN frame): {r['tau_f32_differ']} of {r['tau_values']} torques "
                 f"of 1 mN m or more differ ({r['tau_f32_differ_below_1mNm']} smaller ones); "
                 f"|d tau| / float32 ulp: max {r['tau_diff_over_f32_ulp_max']:.2g}, "
                 f"median (where non-zero) {r['tau_diff_over_f32_ulp_median']:.2g}, sum (the "
                 f"expected number of flips) {r['tau_f32_flips_expected']:.2g}")
    lines.append("per second   max|d tau| (N m)   max|d CoM| (m)   max|d CoP xy| (m)")
    for (s, a), (_, b), (_, c) in zip(r["tau_absdiff_max_Nm_per_s"], r["com_diff_max_m_per_s"],
                                      r["cop_diff_max_m_per_s"]):
        lines.append(f"  {s:3d} s       {a:10.3g}         {b:10.3g}       {c:10.3g}")
    lines.append(f"largest: CoM {r['com_diff_max_m']:.3g} m, CoP {r['cop_diff_max_m']:.3g} m")
    lines.append(f"host verdict: {r['host_verdict']}")
    lines.append(f"PIL  verdict: {r['pil_verdict']}")
    return "\n".join(lines)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("host")
    ap.add_argument("pil")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    r = compare(a.host, a.pil)
    print(format_text(r))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
